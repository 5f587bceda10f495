"""The same bytes whatever ran before: one compile cache, many device layouts, in any
order.

A command run again must never abort, and must write the same file, whatever ran
before it in the same compilation cache: a run with another number of host devices, or
a two-process `jax.distributed` run. (A stored executable loaded for a device layout it
was not built for once aborted XLA here: `xla_sharding.cc Check failed`, exit 134.)
Members are independent and every device's slice is a multiple of 8 members, so the
device count and the chunking change no bit of any member; the npz is compared byte for
byte.
"""

import os
import socket
import subprocess
import sys

from hypothesis import given, settings
from hypothesis import strategies as st

SWEEP = ["bifurcation", "--A", "1.3:1.5:40", "--transient", "40", "--samples", "16", "--quiet"]
SIMULATE = ["simulate", "--A", "1.3:1.5:48", "--t1", "30", "--n-save", "7"]


def _env(cache, devices=None, **extra):
    env = dict(os.environ, JAX_PLATFORMS="cpu", JAXPEND_CACHE_DIR=str(cache))
    env.pop("XLA_FLAGS", None)
    if devices is not None:
        env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={devices}"
    env.update(extra)
    return env


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _two_processes(args, cache):
    port = _free_port()
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "jaxpend", *args],
            env=_env(
                cache,
                JAXPEND_HOST_DEVICES="1",
                JAX_COORDINATOR_ADDRESS=f"127.0.0.1:{port}",
                JAX_NUM_PROCESSES="2",
                JAX_PROCESS_ID=str(rank),
            ),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        for rank in (0, 1)
    ]
    outputs = [p.communicate(timeout=240) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [e.decode()[-1500:] for _, e in outputs]


# One process per device layout, running the sweep and `simulate` as the command line
# does (the compile cache on, as for `jaxpend ...`), to keep this to six processes.
_COMMANDS = """
import json, sys
from jaxpend.cli import main
from jaxpend.cli._compile_cache import enable_compile_cache
enable_compile_cache()
codes = [main(command) for command in json.loads(sys.argv[1])]
sys.exit(max(codes))
"""


def _run_commands(commands, env):
    import json

    done = subprocess.run(
        [sys.executable, "-c", _COMMANDS, json.dumps(commands)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]


# In the fuzz's spirit, the order of the layouts is drawn afresh on every run (one
# example: each layout is a process of its own); any order must give the same bytes,
# and a failure prints the order that broke it. The first layout runs again last. The
# layouts: one device, two (one per core, as the command line chooses here), three (an
# odd count, each device's share padded to a multiple of 8 members), and two processes.
@settings(max_examples=1, derandomize=False, database=None, deadline=None)
@given(order=st.permutations([1, 3, 2, "2 processes"]))
def test_the_same_bytes_after_any_device_layout(tmp_path_factory, order):
    """One cache directory; 1, 3, 2 host devices and two processes in a drawn order,
    then the first layout again: every run exits 0 and writes the same bytes (simulate:
    every layout but the two processes, which only sweeps split)."""
    tmp_path = tmp_path_factory.mktemp("layouts")
    cache = tmp_path / "cache"
    sweeps, simulations = [], []
    for step, devices in enumerate([*order, order[0]]):
        sweep_out = tmp_path / f"sweep-{step}.npz"
        if devices == "2 processes":
            checkpoint = tmp_path / f"ck-{step}"
            _two_processes(
                [
                    *SWEEP,
                    "--chunk-size",
                    "8",
                    "--out",
                    str(sweep_out),
                    "--checkpoint",
                    str(checkpoint),
                ],
                cache,
            )
            # The finished chunks are dropped once the result is written.
            assert not checkpoint.exists()
        else:
            simulate_out = tmp_path / f"simulate-{step}.npz"
            _run_commands(
                [
                    [*SWEEP, "--out", str(sweep_out)],
                    [*SIMULATE, "--out", str(simulate_out)],
                ],
                _env(cache, devices),
            )
            simulations.append((devices, simulate_out.read_bytes()))
        sweeps.append((devices, sweep_out.read_bytes()))
    for runs in (sweeps, simulations):
        first = runs[0][1]
        assert [devices for devices, data in runs if data != first] == [], order
