"""Sweeps over several processes under `jax.distributed`, on this machine.

Two processes (coordinator on 127.0.0.1, one CPU device each, CPU collectives over
gloo) split the chunks of one sweep. A pair killed mid-sweep finishes with `--resume`
to the same bytes as one process's run: members are independent and every chunk has
the same shape, so which process computes a chunk, and when, cannot change a bit.
That an uninterrupted pair writes those bytes too (and drops its checkpoint) is one
of the layouts of tests/test_same_bytes.py.
"""

import os
import socket
import subprocess
import sys
import time

import pytest
from helpers import cli_env

SWEEP = ["bifurcation", "--A", "1.3:1.5:40", "--transient", "40", "--samples", "32", "--quiet"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _env(**extra):
    # One CPU device per process; the session's compilation cache (tests/helpers.py).
    return cli_env(devices=1, **extra)


def _jaxpend(args, env):
    return [sys.executable, "-m", "jaxpend", *args], env


def _start_pair(args, port):
    procs = []
    for rank in (0, 1):
        command, env = _jaxpend(
            args,
            _env(
                JAX_COORDINATOR_ADDRESS=f"127.0.0.1:{port}",
                JAX_NUM_PROCESSES="2",
                JAX_PROCESS_ID=str(rank),
            ),
        )
        procs.append(
            subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        )
    return procs


def _wait(procs, timeout=240):
    outputs = [p.communicate(timeout=timeout) for p in procs]
    codes = [p.returncode for p in procs]
    assert codes == [0, 0], "\n---\n".join(err.decode()[-1500:] for _, err in outputs)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The one-process result, chunked as the two-process runs are."""
    directory = tmp_path_factory.mktemp("one")
    out = directory / "one.npz"
    command, env = _jaxpend([*SWEEP, "--chunk-size", "8", "--out", str(out)], _env())
    subprocess.run(command, env=env, check=True, capture_output=True, timeout=240)
    return out.read_bytes()


def test_killed_two_process_sweep_resumes_to_the_same_bytes(tmp_path, reference):
    out, checkpoint = tmp_path / "two.npz", tmp_path / "ck"
    args = [*SWEEP, "--chunk-size", "8", "--out", str(out), "--checkpoint", str(checkpoint)]
    procs = _start_pair(args, _free_port())
    # Kill both once the first chunks are on disk (a killed worker takes its peer down
    # with it at the next barrier anyway).
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:
        if checkpoint.exists() and any(n.startswith("chunk-") for n in os.listdir(checkpoint)):
            break
        if all(p.poll() is not None for p in procs):
            break
        time.sleep(0.05)
    for p in procs:
        p.kill()
        p.communicate()
    if out.exists():
        pytest.skip("the sweep finished before it could be killed (machine too fast)")
    finished = [n for n in os.listdir(checkpoint) if n.startswith("chunk-")]
    assert 0 < len(finished) < 5, finished
    _wait(_start_pair([*args, "--resume"], _free_port()))
    assert out.read_bytes() == reference
