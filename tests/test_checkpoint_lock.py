"""One writer per output: a sweep's checkpoint is locked for the length of the sweep.

Another process holds the lock here (a plain Python process taking it as the engine
does, so the test needs no second JAX run): a sweep on the same checkpoint is refused
before it reads or writes anything, with or without `resume`, and the refusal names the
process that holds it. Once that process has gone (however it ended), the sweep runs.
"""

import os
import subprocess
import sys
import time

import numpy as np
import pytest
from helpers import SHORT_SWEEP, SHORT_SWEEP_FLAGS

import jaxpend
from jaxpend._core.errors import CheckpointBusyError
from jaxpend.cli import main

_HOLD = """
import sys, time
from jaxpend._engine.checkpoint import CheckpointStore
store = CheckpointStore(sys.argv[1])
store.lock()
print("locked", flush=True)
time.sleep(600)
"""
SWEEP = dict(A=np.linspace(1.3, 1.5, 16), **SHORT_SWEEP, quiet=True)


@pytest.fixture
def held(tmp_path):
    """A checkpoint directory whose lock another live process holds; yields (path, pid)."""
    directory = tmp_path / "out.npz.partial"
    holder = subprocess.Popen(
        [sys.executable, "-c", _HOLD, str(directory)], stdout=subprocess.PIPE, text=True
    )
    assert holder.stdout.readline().strip() == "locked"
    yield directory, holder
    holder.kill()
    holder.wait()


def _files(directory):
    return sorted(os.listdir(directory))


@pytest.mark.parametrize("resume", [False, True])
def test_a_second_sweep_on_a_held_checkpoint_is_refused_and_writes_nothing(held, resume):
    directory, holder = held
    before = _files(directory)
    started = time.monotonic()
    with pytest.raises(CheckpointBusyError, match=f"in use by process {holder.pid} on "):
        jaxpend.bifurcation(**SWEEP, checkpoint=str(directory), resume=resume)
    # Refused at once (nothing to wait for), and nothing written: no manifest, no chunk.
    assert time.monotonic() - started < 60
    assert _files(directory) == before == ["lock"]


def test_the_command_line_names_the_running_process(held, tmp_path, capsys):
    directory, holder = held
    out = tmp_path / "out.npz"
    argv = ["bifurcation", "--A", "1.3:1.5:16", *SHORT_SWEEP_FLAGS]
    assert main([*argv, "--quiet", "--out", str(out), "--resume"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"in use by process {holder.pid}" in err, err
    assert not out.exists() and _files(directory) == ["lock"]


def test_a_lock_dies_with_its_process(held):
    directory, holder = held
    holder.kill()
    holder.wait()
    # The operating system released the lock: the sweep runs.
    result = jaxpend.bifurcation(**SWEEP, checkpoint=str(directory))
    assert result.period.shape == (16,)
