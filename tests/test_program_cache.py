"""The program cache (`_program_cache.py`): a stored program is the program `jit`
compiles (the same bits), is found again without tracing, and is used only for the
very call it was built from."""

import json
import os
import subprocess
import sys

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxpend import _program_cache, simulate
from jaxpend.models import DampedDrivenPendulum, Duffing, as_parameter


@pytest.fixture
def programs(tmp_path):
    """The program cache on, in a directory of its own, with nothing loaded."""
    directory = tmp_path / "programs"

    def forget():
        for state in (_program_cache._loaded, _program_cache._preloading, _program_cache._used):
            state.clear()

    _program_cache.enable(str(directory))
    forget()
    yield directory
    _program_cache.enable(None)
    forget()


def _entries(directory):
    return sorted(p.name for p in directory.glob("*.program")) if directory.exists() else []


def _run(model, **keywords):
    # Saved at whole drive periods: the smaller on-grid program, quicker to compile.
    period = float(np.ravel(model.drive_period)[0])
    ts = period * np.arange(4)
    return np.asarray(simulate(model, t1=ts[-1], ts=ts, **keywords).ys)


def test_a_stored_program_gives_the_bits_of_jit(programs):
    model = DampedDrivenPendulum(A=np.linspace(1.3, 1.5, 5))
    _program_cache.enable(None)
    plain = _run(model)
    _program_cache.enable(str(programs))
    stored = _run(model)  # compiled and stored
    assert len(_entries(programs)) == 1
    _program_cache._loaded.clear()
    loaded = _run(model)  # read back from the file
    assert np.array_equal(plain, stored) and np.array_equal(plain, loaded)


def test_each_different_call_has_its_own_program(programs):
    model = DampedDrivenPendulum(A=np.linspace(1.3, 1.5, 5))
    _run(model)
    _run(model)  # the same call: no new entry
    assert len(_entries(programs)) == 1
    _run(model, precision="float32")  # another dtype
    _run(DampedDrivenPendulum(A=np.linspace(1.3, 1.5, 6)))  # another shape
    _run(Duffing(gamma=np.linspace(0.2, 0.4, 5)))  # another model
    assert len(_entries(programs)) == 4
    # The same shapes with other values reuse the program (values, the step and the
    # step count are arguments of the program).
    other_values = DampedDrivenPendulum(A=np.linspace(1.0, 1.2, 5))
    others = [_run(other_values), _run(other_values, steps_per_period=16)]
    assert len(_entries(programs)) == 4
    _program_cache.enable(None)
    assert np.array_equal(others[0], _run(other_values))
    assert np.array_equal(others[1], _run(other_values, steps_per_period=16))


class _UsersPendulum(DampedDrivenPendulum):
    """A user's model: its code is outside jaxpend, so outside the key."""

    extra: jnp.ndarray = eqx.field(default=0.0, converter=as_parameter)


def test_calls_it_cannot_key_are_not_cached(programs):
    _run(_UsersPendulum(A=np.linspace(1.3, 1.5, 5)))  # a class from outside jaxpend
    _run(DampedDrivenPendulum(A=jnp.linspace(1.3, 1.5, 5)))  # a JAX array argument
    assert _entries(programs) == []


def test_an_unreadable_entry_is_compiled_again(programs):
    model = DampedDrivenPendulum(A=np.linspace(1.3, 1.5, 5))
    expected = _run(model)
    (entry,) = programs.glob("*.program")
    entry.write_bytes(entry.read_bytes()[:1000])  # truncated
    _program_cache._loaded.clear()
    assert np.array_equal(_run(model), expected)
    assert entry.stat().st_size > 1000  # stored again, whole


def test_the_key_follows_the_environment(programs, monkeypatch):
    """XLA's flags and JAX's configuration are part of the key: a program compiled
    under other settings is never taken for this one."""
    leaves, treedef = jax.tree_util.tree_flatten((np.zeros(3),))
    static = (None,)

    def key():
        return _program_cache._key(test_the_key_follows_the_environment, leaves, treedef, static)

    first = key()
    assert first == key()
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_enable_fast_math=true")
    assert key() != first
    monkeypatch.delenv("XLA_FLAGS")
    with jax.default_matmul_precision("float32"):
        assert key() != first
    assert key() == first


_CLI = """
import json, sys
from jaxpend._compile_cache import compile_counter
counts = compile_counter()
from jaxpend.cli import main
code = main()
print(json.dumps(dict(counts, code=code)))
"""


def _command(tmp_path, index):
    """One `jaxpend simulate` process on the cache in tmp_path: (counts, file bytes)."""
    out = tmp_path / f"s{index}.npz"
    env = dict(os.environ, JAXPEND_CACHE_DIR=str(tmp_path / "cache"))
    argv = ["simulate", "--A", "1.3:1.4:6", "--t1", "20", "--n-save", "9", "--out", str(out)]
    done = subprocess.run(
        [sys.executable, "-c", _CLI, *argv], capture_output=True, text=True, env=env, timeout=300
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1]), out.read_bytes()


def test_a_second_command_traces_nothing(tmp_path):
    """`jaxpend simulate` processes sharing a cache: the second loads its program (no
    tracing, lowering or compiling) and writes the same bytes as the first (whose
    program is jit's: test_a_stored_program_gives_the_bits_of_jit). With the stored
    program gone but JAX's cache entry there, a third runs the program JAX loads
    (which cannot be serialized again) and stores nothing."""
    (first, bytes_first), (second, bytes_second) = [_command(tmp_path, i) for i in range(2)]
    # One program: the integration (building the model and grid runs none of its own).
    assert first["programs"] == 1 and first["trace_s"] > 0
    assert second["programs"] == 0 and second["trace_s"] == 0 and second["lower_s"] == 0
    assert bytes_first == bytes_second
    programs = tmp_path / "cache" / "programs"
    for entry in programs.glob("*.program"):
        entry.unlink()
    third, bytes_third = _command(tmp_path, 2)
    assert third["cache_hits"] == 1 and third["compiles"] == 0
    assert _entries(programs) == [] and bytes_third == bytes_first


def test_a_sweep_chunk_is_stored_and_gives_the_bits_of_jit(programs):
    """The sweep engine's chunk program (inputs laid out over the devices) goes through
    the cache too."""
    import jaxpend

    settings = dict(A=np.linspace(1.40, 1.48, 6), transient=40, samples=8)
    _program_cache.enable(None)
    plain = jaxpend.bifurcation(**settings).data
    _program_cache.enable(str(programs))
    stored = jaxpend.bifurcation(**settings).data
    assert len(_entries(programs)) == 1
    _program_cache._loaded.clear()
    loaded = jaxpend.bifurcation(**settings).data
    for name in plain:
        assert np.array_equal(plain[name], stored[name], equal_nan=True), name
        assert np.array_equal(plain[name], loaded[name], equal_nan=True), name


def test_a_static_value_is_described_whole_or_not_at_all():
    """A static argument is keyed by every field, recursively; one holding anything
    but plain values and jaxpend's own classes cannot be keyed (its code or state is
    outside what the key sees)."""
    from jaxpend import Period, StroboscopicSamples, SweepKernel
    from jaxpend._stepping import DEFAULT_SOLVER

    def kernel(*observables):
        return SweepKernel.for_model(
            DampedDrivenPendulum(),
            observables,
            transient=4,
            periods=8,
            samples=8,
            solver=DEFAULT_SOLVER,
            steps_per_period=32,
        )

    described = _program_cache._static_value(kernel(StroboscopicSamples(), Period()))
    assert described is not None
    assert described != _program_cache._static_value(
        kernel(StroboscopicSamples(), Period(tol=1e-3))
    )

    class UsersSamples(StroboscopicSamples):  # a subclass defined outside jaxpend
        pass

    assert _program_cache._static_value(kernel(UsersSamples())) is None
    assert _program_cache._static_value((1, lambda: 0)) is None
    assert _program_cache._static_value((1, "a", None, np.dtype("float32"))) is not None


def test_the_oldest_entries_go_beyond_the_limit(programs, monkeypatch):
    programs.mkdir()
    for age, name in enumerate(["new", "middle", "old"]):
        path = programs / f"{name}.program"
        path.write_bytes(b"x")
        os.utime(path, (1e9 - age, 1e9 - age))
    (programs / "other.txt").write_bytes(b"not an entry")
    monkeypatch.setattr(_program_cache, "_MAX_ENTRIES", 2)
    _program_cache._evict()
    assert _entries(programs) == ["middle.program", "new.program"]
    assert (programs / "other.txt").exists()


def test_a_stored_program_that_fails_is_dropped_and_jit_answers(programs, monkeypatch):
    """A stored program that fails when run (as one JAX loaded from its own cache and
    serialized again does) costs nothing but the fallback to `jit`, and is removed."""
    model = DampedDrivenPendulum(A=np.linspace(1.3, 1.5, 5))
    expected = _run(model)
    (entry,) = programs.glob("*.program")
    _program_cache._loaded.clear()

    def broken(leaves):
        raise RuntimeError("NOT_FOUND: Function wrapped_broadcast not found")

    monkeypatch.setattr(_program_cache, "_load", lambda key: broken)
    assert np.array_equal(_run(model), expected)
    assert not entry.exists()


def test_a_command_preloads_what_it_used_last_time(programs):
    """`remember` notes the programs a command called; `preload` reads them in the
    background next time, and a call takes one only under its own key (a stale or
    foreign hint changes nothing)."""
    model = DampedDrivenPendulum(A=np.linspace(1.3, 1.5, 5))
    expected = _run(model)
    _program_cache.remember("simulate")
    (key,) = _program_cache._used
    hint = programs / "last"
    (note,) = hint.iterdir()
    assert note.read_text().split() == [key]
    # A new process, as far as the cache can tell: nothing loaded; a stale key noted too.
    _program_cache._loaded.clear()
    note.write_text(f"{'0' * 64}\n{key}\n")
    _program_cache.preload("simulate")
    assert set(_program_cache._preloading) == {"0" * 64, key}
    assert np.array_equal(_run(model), expected)
    assert key not in _program_cache._preloading and key in _program_cache._loaded
    assert _program_cache._preloading.pop("0" * 64).result() is None  # no such program
    _program_cache.preload("another command")  # never run: nothing to read
    assert _program_cache._preloading == {}
