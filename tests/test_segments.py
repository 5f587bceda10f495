"""Segmented passes: the same bits as one program, and progress within a chunk.

A long chunk runs as the pass's steps with its loops cut into segments (`_pass.py`,
"Segments"; `_sweep.py`, "Progress"). The reference is the one-program pass of the same
members: every output must be equal bit for bit (`np.array_equal`, NaN where NaN), for
a transient and a window that no segment length here divides. Sizes are tiny (8
members, tens of periods) so that the suite stays fast; what is tested is where the
loops are cut, which does not need long runs.
"""

import io
import json
import subprocess
import sys
import warnings

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import cli_env

import jaxpend
import jaxpend._engine.executor as engine
import jaxpend._engine.progress as progress_module
from jaxpend import DampedDrivenPendulum
from jaxpend._integration.one_pass import PassPlan, integrate_pass
from jaxpend._integration.settings import PassSettings
from jaxpend.models._base import angles_of

A_VALUES = np.linspace(1.40, 1.48, 8)
# 41 + 23 periods: no segment length used below (3, 5, 7, 13) divides either, nor the
# 63 periods of the one loop without tangents (41 + 22: the last period is `finish`'s).
SETTINGS = dict(transient=41, samples=10, periods=23)


def _assert_same_bits(a: dict, b: dict):
    assert sorted(a) == sorted(b)
    for name in a:
        x, y = np.asarray(a[name]), np.asarray(b[name])
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert np.array_equal(x, y, equal_nan=True), name


def _cuts(length: int, every: int):
    return [(a, min(a + every, length)) for a in range(0, length, every)]


def test_pass_with_history_in_segments_is_the_one_program_pass_bit_for_bit():
    # The history is a pass option the sweeps do not use (`tangent_lyapunov` does), so
    # it is tested on the pass itself. Renormalising every 3 periods, cuts every 5
    # periods fall between renormalisations. Where the loops are cut does not depend
    # on the method, so Heun steps here (2 stages: its programs compile about three times
    # faster than Dopri8's). The default Dopri8 in segments, tangents included, is
    # test_sweep_in_segments_is_the_one_program_sweep_bit_for_bit[lyapunov-map].
    heun = diffrax.Heun()
    model = DampedDrivenPendulum(A=jnp.asarray(A_VALUES))
    y0 = jnp.stack([jnp.full(8, 0.5), jnp.zeros(8)])
    settings = dict(
        angles=angles_of(model),
        transient=41,
        periods=24,  # a multiple of renormalize_every, as the pass requires
        samples=10,
        solver=heun,
        steps_per_period=32,
        k=2,
        renormalize_every=3,
        history=True,
    )
    pass_settings = PassSettings(
        transient=41, periods=24, samples=10, steps_per_period=32, solver=heun
    )
    plan = PassPlan(pass_settings, angles_of(model), k=2, renormalize_every=3, history=True)
    whole = jax.jit(lambda model, y0: integrate_pass(model, y0, **settings))(model, y0)
    # Each step its own program, the bounds traced and the carry donated, as the engine
    # runs them; the transient cut every 7 periods, the window every 5.
    advance = jax.jit(plan.advance, static_argnums=0, donate_argnums=2)
    carry = jax.jit(plan.start)(model, y0)
    assert plan.loops == (plan.transient, plan.window_loop)  # with tangents, two loops
    for start, stop in _cuts(plan.transient, 7):
        carry = advance(0, model, carry, start, stop)
    for start, stop in _cuts(plan.window_loop, 5):
        carry = advance(1, model, carry, start, stop)
    cut = jax.jit(plan.finish)(carry)
    names = ("samples", "turns", "log_stretch", "history", "finite")
    _assert_same_bits(
        {name: getattr(whole, name) for name in names}, {name: getattr(cut, name) for name in names}
    )
    assert whole.history.shape == (24, 2, 8)


@pytest.fixture
def segments(monkeypatch):
    """`segments(every)`: every chunk of a sweep with progress shown runs in segments of
    `every` periods, with a progress line per completed segment; returns the list of
    (loop, start, stop) that the engine dispatches."""
    cuts = []
    advance = engine._advance_jit

    def recorded(kernel, loop, mesh, model, carry, start, stop):
        cuts.append((loop, start, stop))
        return advance(kernel, loop, mesh, model, carry, start, stop)

    def cut_every(every):
        monkeypatch.setattr(engine, "SEGMENTED_FROM_SECONDS", 0.0)
        monkeypatch.setattr(engine._SegmentClock, "periods", lambda self, cost: every)
        monkeypatch.setattr(progress_module, "_LINE_SECONDS", 0.0)
        monkeypatch.setattr(engine, "_advance_jit", recorded)
        return cuts

    return cut_every


# The drivers' keywords: the orbit diagram and the Lyapunov map. Between them they cover
# the period map's kernel too, which is the orbit diagram's without its samples as
# outputs: the bifurcation case segments the pass without tangents and finishes
# `Period` on it; the Lyapunov map's is a grid of two parameters (omega per member,
# split over the devices with the batch, as in a period map).
SWEEPS = {
    "bifurcation": (jaxpend.bifurcation, dict(A=A_VALUES, **SETTINGS)),
    "lyapunov-map": (
        jaxpend.lyapunov_map,
        dict(A=A_VALUES[:4], omega=[0.6, 0.7], keep_samples=True, **SETTINGS),
    ),
}


@pytest.mark.parametrize("name", list(SWEEPS))
def test_sweep_in_segments_is_the_one_program_sweep_bit_for_bit(name, segments, capsys):
    driver, keywords = SWEEPS[name]
    whole = driver(**keywords, quiet=True)  # a short chunk: one program
    cuts = segments(13)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # e.g. a donated buffer that could not be used
        cut = driver(**keywords, quiet=False)
    if name == "lyapunov-map":  # with tangents: the transient, then the window
        expected = [(0, a, b) for a, b in _cuts(41, 13)] + [(1, a, b) for a, b in _cuts(23, 13)]
    else:  # one loop: the transient and the window but its last period (`finish`'s)
        expected = [(0, a, b) for a, b in _cuts(41 + 22, 13)]
    assert cuts == expected
    _assert_same_bits(whole.data, cut.data)
    assert capsys.readouterr().err.count("\n") == len(cuts)  # a line per segment, the last


def test_progress_moves_within_one_chunk_with_the_time_left(segments, capsys):
    # One chunk of 8 members, the orbit diagram above (its compiled segments), in
    # segments of 3 periods: 21 of its one loop's 63 (the transient's 41, the window's 22).
    cuts = segments(3)
    jaxpend.bifurcation(A=A_VALUES, **SETTINGS, quiet=False)
    lines = capsys.readouterr().err.splitlines()
    assert len(cuts) == 21 and lines[-1].startswith("bifurcation: 8/8 points (100%)")
    shares = [float(line.split("(")[1].split("%")[0]) for line in lines[:-1]]
    # A report per segment but the last (which `collect` waits for), each further on,
    # with a time left.
    assert len(shares) == len(cuts) - 1 and all(0 < s < 100 for s in shares)
    assert shares == sorted(shares) and len(set(shares)) == len(shares)
    assert all(line.endswith(" left") for line in lines[:-1])


@pytest.mark.parametrize("quiet", [False, True])
def test_a_short_chunk_stays_one_program_whether_or_not_anyone_watches(quiet, monkeypatch, capsys):
    # The usual case (a chunk of well under the 4 s threshold at the reference speed):
    # whether progress is shown changes nothing in what runs.
    monkeypatch.setattr(engine, "_advance_jit", None)  # any segment would fail
    jaxpend.bifurcation(A=A_VALUES, **SETTINGS, quiet=quiet)
    err = capsys.readouterr().err
    assert err == "" if quiet else err.startswith("bifurcation: 8/8 points (100%)")


def test_a_long_chunk_runs_in_segments_even_when_quiet(segments, capsys):
    cuts = segments(13)
    jaxpend.bifurcation(A=A_VALUES, **SETTINGS, quiet=True)
    assert cuts and capsys.readouterr().err == ""


def test_segment_lengths_follow_the_measured_speed(monkeypatch):
    monkeypatch.setattr(engine, "_SEGMENT_SECONDS", 1.0)
    monkeypatch.setattr(engine, "_SEGMENT_GROWTH", 4.0)
    clock = engine._SegmentClock(seconds_per_unit=1e-3)  # the guess: 1 ms per unit
    assert clock.periods(cost=10) == 100  # 1 s of guessed work
    # It ran 4x slower than guessed: the next segment is 4x shorter.
    now = [100.0]
    monkeypatch.setattr(engine.time, "perf_counter", lambda: now[0])
    clock.observe(units=1000, queued_at=96.0)
    assert clock.periods(cost=10) == 25
    # It then ran 100x faster: growth is capped at 4x a step.
    now[0] = 100.025
    clock.observe(units=250, queued_at=99.0)
    assert clock.periods(cost=10) == 100
    assert clock.periods(cost=10**9) == 1  # at least a period


def test_tqdm_bar_takes_fractions_of_a_chunk(monkeypatch):
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    progress = progress_module.Progress(16, "probe", quiet=False)
    progress.partial(0.25)
    progress.partial(3.5)
    assert progress.bar.n == pytest.approx(3.5)
    progress.finished(16)
    assert progress.bar.n == 16
    progress.close()
    assert "probe" in terminal.getvalue()


# Whether a segment needs a program of its own, and whether the programs are cached,
# does not depend on the method: Heun steps (its programs compile about three times
# faster than Dopri8's, which test_sweep_in_segments_is_the_one_program_sweep_bit_for_bit
# segments in this process).
_SEGMENTED = """
import json, sys
import diffrax
import numpy as np
from jaxpend.cli._compile_cache import compile_counter, enable_compile_cache
enable_compile_cache()
counts = compile_counter()
import jaxpend, jaxpend._engine.executor as engine
every = int(sys.argv[1])
engine.SEGMENTED_FROM_SECONDS = 0.0
engine._SegmentClock.periods = lambda self, cost: every
result = jaxpend.bifurcation(A=np.linspace(1.40, 1.48, 8), lyapunov=True, quiet=False,
                             transient=41, samples=10, periods=23, solver=diffrax.Heun())
np.savez(sys.argv[2], **result.data)
print(json.dumps(counts))
"""


def test_segments_on_two_devices_compile_once_and_are_cached(tmp_path, monkeypatch):
    """Two processes on two devices share a compile cache: the first cuts each loop
    once, the second every 7 periods. The second compiles nothing: no step holds a host
    callback (all were written to the cache), and no segment needed a program of its
    own (each segment's carry is sharded like the one before). Both give the bits of one
    program on one device."""
    env = cli_env(devices=2, cache=tmp_path / "xla")  # a cache of their own
    runs = []
    for every in (100, 7):
        out = tmp_path / f"every-{every}.npz"
        done = subprocess.run(
            [sys.executable, "-c", _SEGMENTED, str(every), str(out)],
            env=env,
            capture_output=True,
            text=True,
            timeout=180,
        )
        assert done.returncode == 0, done.stderr
        with np.load(out) as data:
            runs.append((json.loads(done.stdout.strip().splitlines()[-1]), dict(data)))
    (first, once), (second, cut) = runs
    assert first["compiles"] >= 4  # start, a segment of each loop, finish
    assert second["compiles"] == 0 and second["cache_hits"] == first["programs"]
    keywords = dict(transient=41, samples=10, periods=23, solver=diffrax.Heun())
    first = jax.local_devices()[:1]
    monkeypatch.setattr(jax, "local_devices", lambda *args, **kwargs: first)
    whole = jaxpend.bifurcation(A=np.linspace(1.40, 1.48, 8), lyapunov=True, **keywords)
    _assert_same_bits(once, whole.data)
    _assert_same_bits(cut, whole.data)
