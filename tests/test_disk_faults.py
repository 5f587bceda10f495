"""Faults of the disk during a sweep: disk full, a read-only file system found late.

Each test mounts a small tmpfs (root only; skipped where mounting is not allowed), runs
a 3-chunk `jaxpend bifurcation` in-process with its output or checkpoint there, and
asserts what the user is promised (docs/robustness.md, "Faults on the disk"):

- exit status 1 and one line on stderr naming the file and saying what to do;
- no file under the output name, no temporary file left behind;
- the chunks finished before the fault kept, and `--resume`, once the space is back,
  completes with arrays bit-identical to an uninterrupted run.

The tmpfs sizes are computed from the real chunk sizes of that run (measured first),
so the fault falls where each test wants it: the second chunk, or the final file.
"""

import contextlib
import io
import os
import subprocess

import numpy as np
import pytest

from jaxpend.cli import main

PAGE = 4096  # tmpfs allocates whole pages
ARGS = ["bifurcation", "--A", "1.3:1.5:40", "--transient", "2", "--samples", "64"]
ARGS += ["--chunk-size", "16", "--quiet"]  # 3 chunks: 16, 16 and 8 members


def _run(argv):
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, err.getvalue()


def _pages(n_bytes: int) -> int:
    return -(-n_bytes // PAGE) * PAGE


@pytest.fixture
def tmpfs(tmp_path):
    """mount(size) -> a fresh tmpfs directory of `size` bytes; remount(path, options)."""
    mounted = []

    def mount(size: int):
        path = tmp_path / f"disk{len(mounted)}"
        path.mkdir()
        done = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
            capture_output=True,
        )
        if done.returncode:
            pytest.skip(f"cannot mount a tmpfs here: {done.stderr.decode().strip()}")
        mounted.append(path)
        return path

    yield mount
    for path in mounted:
        subprocess.run(["umount", "-l", str(path)], capture_output=True)


def remount(path, options: str) -> None:
    subprocess.run(["mount", "-o", f"remount,{options}", str(path)], check=True)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run's arrays, and the sizes of its manifest and chunk files."""
    import jaxpend._engine.checkpoint as sweep_module

    directory = tmp_path_factory.mktemp("reference")
    out = directory / "out.npz"
    keep = sweep_module.discard_checkpoint
    sweep_module.discard_checkpoint = lambda path: None  # keep the chunks, to measure
    try:
        status, err = _run([*ARGS, "--out", str(out)])
    finally:
        sweep_module.discard_checkpoint = keep
    assert status == 0, err
    partial = directory / "out.npz.partial"
    sizes = {name: os.path.getsize(partial / name) for name in os.listdir(partial)}
    with np.load(out) as data:
        arrays = {name: data[name] for name in data.files}
    return arrays, sizes, os.path.getsize(out)


def _assert_clean(directory, out_name="out.npz"):
    names = os.listdir(directory)
    assert out_name not in names
    assert not [n for n in names if n.startswith(".tmp-")], names


def _assert_same(path, arrays):
    with np.load(path) as data:
        assert sorted(data.files) == sorted(arrays)
        for name in arrays:  # bit for bit: the resumed run reads the same chunks back
            np.testing.assert_array_equal(data[name], arrays[name], strict=True)


def test_disk_full_while_writing_a_chunk_keeps_the_finished_ones(tmpfs, reference):
    arrays, sizes, _ = reference
    # Room for the manifest and the first chunk, not the second (same size as the first).
    room = (
        _pages(sizes["manifest.json"]) + _pages(sizes["lock"]) + _pages(sizes["chunk-000000.npz"])
    )
    disk = tmpfs(room + PAGE)
    out = disk / "out.npz"
    status, err = _run([*ARGS, "--out", str(out)])
    assert status == 1, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert "no space left" in lines[0] and "chunk-000001.npz" in lines[0], lines[0]
    assert "--resume" in lines[0] and "1 finished chunk is kept" in lines[0], lines[0]
    _assert_clean(disk)
    partial = disk / "out.npz.partial"
    _assert_clean(partial)
    assert sorted(os.listdir(partial)) == ["chunk-000000.npz", "lock", "manifest.json"]
    remount(disk, "size=4m")
    status, err = _run([*ARGS, "--out", str(out), "--resume"])
    assert status == 0, err
    _assert_same(out, arrays)
    assert not partial.exists()  # dropped once the output is written


def test_disk_full_while_writing_the_result_keeps_every_chunk(tmpfs, reference):
    arrays, sizes, out_bytes = reference
    chunks = sum(_pages(size) for size in sizes.values())
    assert out_bytes > PAGE  # the result needs more than the one page left below
    disk = tmpfs(chunks + PAGE)
    out = disk / "out.npz"
    status, err = _run([*ARGS, "--out", str(out)])
    assert status == 1, err
    line = err.strip()
    assert "\n" not in line and "no space left" in line and repr(str(out)) in line, line
    assert "3 finished chunks are kept" in line, line
    _assert_clean(disk)
    assert len([n for n in os.listdir(disk / "out.npz.partial") if n.startswith("chunk-")]) == 3
    remount(disk, "size=4m")
    status, err = _run([*ARGS, "--out", str(out), "--resume"])
    assert status == 0, err
    _assert_same(out, arrays)


def test_read_only_output_found_at_write_time(tmpfs, reference, tmp_path, monkeypatch):
    import jaxpend.cli._sweep_outputs as command

    arrays, _, _ = reference
    disk = tmpfs(4 * 1024**2)
    checkpoint = tmp_path / "chunks"
    remount(disk, "ro")
    out = disk / "out.npz"
    # The up-front probe refuses a read-only directory (exit 2, tested elsewhere); here
    # the file system turns read-only after it, as a remount or a failing disk does.
    checked = []
    monkeypatch.setattr(command, "check_writable", lambda *a, **k: checked.append(a))
    status, err = _run([*ARGS, "--out", str(out), "--checkpoint", str(checkpoint)])
    assert checked, "the probe was not replaced: the test would not reach the write"
    assert status == 1, err
    line = err.strip()
    assert "\n" not in line and "read-only file system" in line and str(out) in line, line
    assert str(checkpoint) in line and "--resume" in line, line
    assert os.listdir(disk) == []
    remount(disk, "rw")
    status, err = _run([*ARGS, "--out", str(out), "--checkpoint", str(checkpoint), "--resume"])
    assert status == 0, err
    _assert_same(out, arrays)


def test_unwritable_output_directory_is_refused_before_any_work(tmpfs):
    disk = tmpfs(PAGE * 4)
    remount(disk, "ro")
    status, err = _run([*ARGS, "--out", str(disk / "out.npz")])
    assert status == 2, err
    assert "--out: cannot write to" in err and "\n" not in err.strip(), err
