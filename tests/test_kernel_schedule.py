"""The kernel's schedule (`_integration/blocks.py`) changes no bit of any result.

The reference is the flat pass (the whole batch at once, the schedule before blocks).
Every output is compared with `np.array_equal` (NaN where NaN): the pass's record in
float64 and float32, with and without tangent vectors (history and renormalising every
2 periods included), for batches that no block size divides; the pass cut into
segments as the engine runs it; and, in a subprocess with two host devices and XLA's
loops compiled as single kernels (`HOISTED_LOOPS_FLAG`), the sweep drivers against the
same sweeps computed here by the flat pass, its loops dispatched. Batches are small and
runs short (8 steps per period, a few periods): what is tested is where the blocks are
cut, which does not need
long runs, except for the one batch of 4096 members that guards the Gram-Schmidt sums,
which XLA rounds otherwise from ~2048 members up than below.
"""

import json
import os
import subprocess
import sys

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxpend
from jaxpend._integration.blocks import (
    FLAT,
    HOISTED_LOOPS_FLAG,
    BlockSchedule,
    loops_hoisted,
    schedule_for,
)
from jaxpend._integration.one_pass import PassPlan, integrate_pass
from jaxpend._integration.settings import PassSettings
from jaxpend._integration.stepping import DEFAULT_SOLVER

RECORD = ("samples", "turns", "log_stretch", "history", "finite")


def _model_and_state(n, dtype, per_member_omega):
    A = np.linspace(1.0, 1.5, n)
    omega = np.linspace(0.5, 0.9, n) if per_member_omega else 2.0 / 3.0
    model = jaxpend.DampedDrivenPendulum(A=A, omega=omega)
    model = jax.tree_util.tree_map(lambda p: np.asarray(p, dtype), model)
    y0 = jnp.stack([jnp.full(n, 0.5, dtype), jnp.linspace(-1.0, 1.0, n, dtype=dtype)])
    return model, y0


def _pass(schedule, model, y0, solver=DEFAULT_SOLVER, **settings):
    def run(model, y0):
        return integrate_pass(model, y0, angles=(0,), solver=solver, schedule=schedule, **settings)

    record = jax.jit(run)(model, y0)
    return {name: getattr(record, name) for name in RECORD}


def _assert_same_bits(a: dict, b: dict):
    assert sorted(a) == sorted(b)
    for name in a:
        if a[name] is None:
            assert b[name] is None, name
            continue
        x, y = np.asarray(a[name]), np.asarray(b[name])
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert np.array_equal(x, y, equal_nan=True), name


@pytest.mark.parametrize(
    "precision, k, members, schedule",
    [
        # Tangents, history, renormalising every 2 periods, in two groups (as on two
        # devices) of 2048 members, which no block of 24 divides (each group's last block
        # is padded). From ~2048 members on, XLA rounds the sums of Gram-Schmidt
        # otherwise than for a block of a few dozen: they must stay over the whole batch.
        ("float64", 2, 4096, BlockSchedule(block=24, groups=2)),
        ("float32", 0, 203, BlockSchedule(block=8)),
    ],
)
def test_blocks_give_the_flat_pass_bit_for_bit(precision, k, members, schedule):
    # No transient: its loop goes through the same blocks (the segments and the sweeps
    # below run it), and each loop is one more Dopri8 step for XLA to compile.
    settings = dict(
        transient=0,
        periods=4,
        samples=3,
        steps_per_period=8,
        k=k,
        renormalize_every=2 if k else 1,
        history=bool(k),
    )
    model, y0 = _model_and_state(members, np.dtype(precision), per_member_omega=bool(k))
    _assert_same_bits(_pass(FLAT, model, y0, **settings), _pass(schedule, model, y0, **settings))


def test_blocks_in_segments_give_the_one_program_pass():
    # The engine may run a long chunk as segments of periods with traced bounds, each
    # segment running every block over its periods. How the two cuts compose does not
    # depend on the method, so Heun steps here (2 stages: its programs compile about
    # three times faster than Dopri8's); Dopri8 in blocks is the test above, and in
    # segments tests/test_segments.py.
    heun = diffrax.Heun()
    model, y0 = _model_and_state(77, np.float64, per_member_omega=True)
    settings = dict(transient=5, periods=4, samples=2, steps_per_period=8)
    whole = _pass(FLAT, model, y0, solver=heun, **settings)
    pass_settings = PassSettings(precision="float64", solver=heun, **settings)
    plan = PassPlan(pass_settings, (0,), schedule=BlockSchedule(16))
    advance = jax.jit(plan.advance, static_argnums=0)
    carry = jax.jit(plan.start)(model, y0)
    assert plan.loops == (5 + 3,)  # no tangents: the transient and the window in one loop
    for start, stop in ((0, 2), (2, 5), (5, 6), (6, 8)):
        carry = advance(0, model, carry, start, stop)
    record = jax.jit(plan.finish)(carry)
    _assert_same_bits(whole, {name: getattr(record, name) for name in RECORD})


def test_schedule_for():
    blocks = dict(components=2, devices=2, cores=2)
    assert schedule_for("gpu", 10**5, **blocks) == FLAT
    assert schedule_for("cpu", 10**5, components=2, devices=1, cores=2) == FLAT  # XLA's threads
    assert schedule_for("cpu", 10**5, hoisted=False, **blocks) == BlockSchedule(64, 2)
    assert schedule_for("cpu", 10**5, hoisted=True, **blocks) == BlockSchedule(256, 2)
    assert schedule_for("cpu", 10**5, components=6, devices=2, cores=2, hoisted=True) == (
        BlockSchedule(80, 2)
    )
    assert schedule_for("cpu", 100, hoisted=True, **blocks) == FLAT  # one block per device
    assert schedule_for("cpu", 10**5 + 1, hoisted=True, **blocks) == FLAT  # not shardable
    assert loops_hoisted(f"--xla_force_host_platform_device_count=2 {HOISTED_LOOPS_FLAG}")
    assert not loops_hoisted(
        "--xla_backend_extra_options=xla_cpu_small_while_loop_byte_threshold=1024"
    )
    assert not loops_hoisted("")
    with pytest.raises(ValueError, match="multiple of 8"):
        BlockSchedule(block=12)


# The sweep of the subprocess: 203 members in chunks of 112 (56 per device), which no
# block divides, with the tangent spectrum.
SWEEPS = r"""
import json, sys
import numpy as np
import jaxpend
import jaxpend._integration.blocks as blocks
blocks._cores = lambda: 1  # blocks on every device, whatever this machine's cores
A = np.linspace(1.0, 1.5, 203)
out = {}
sweep = jaxpend.bifurcation(A=A, transient=6, samples=4, lyapunov=True, steps_per_period=8,
                            chunk_size=112, quiet=True)
for key, value in sweep.data.items():
    out[key] = np.asarray(value)
np.savez(sys.argv[1], **out)
print(json.dumps({"devices": len(__import__("jax").devices()), "hoisted": blocks.loops_hoisted()}))
"""


def test_sweeps_with_hoisted_loops_and_blocks_match_the_flat_dispatched_pass(tmp_path, monkeypatch):
    import jaxpend._integration.blocks as blocks

    monkeypatch.setattr(blocks, "_cores", blocks._cores)  # restored after the script's patch
    path = tmp_path / "two.npz"
    env = dict(
        os.environ,
        JAX_PLATFORMS="cpu",
        XLA_FLAGS=f"--xla_force_host_platform_device_count=2 {HOISTED_LOOPS_FLAG}",
    )
    done = subprocess.run(
        [sys.executable, "-c", SWEEPS, str(path)], env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert json.loads(done.stdout.splitlines()[-1]) == {"devices": 2, "hoisted": True}
    # Here: the test process's two devices (conftest.py), loops dispatched stage by stage
    # (no hoisting flag), and the flat pass.
    monkeypatch.setattr(blocks, "schedule_for", lambda *args, **keywords: FLAT)
    namespace = {}
    exec(SWEEPS.replace("np.savez(sys.argv[1], **out)", "").rsplit("print(", 1)[0], namespace)
    here, there = namespace["out"], np.load(path)
    assert sorted(here) == sorted(there.files)
    for name in here:
        assert np.array_equal(here[name], there[name], equal_nan=True), name
