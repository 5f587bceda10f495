"""The CLI's persistent compilation cache: a second process compiles nothing.

Reference: JAX's own compilation events (`compile_counter`), in two fresh processes
that jit the same function with the cache in a temporary directory.
"""

import json
import os
import stat
import subprocess
import sys

from jaxpend.cli._compile_cache import cache_dir

_PROGRAM = """
import json
from jaxpend.cli._compile_cache import compile_counter, enable_compile_cache
path = enable_compile_cache()
counts = compile_counter()
import jax, jax.numpy as jnp
jax.block_until_ready(jax.jit(lambda x: jnp.sin(x) * 3.0 + x)(jnp.arange(5.0)))
print(json.dumps({"path": path, **counts}))
"""


def _run(env):
    out = subprocess.run(
        [sys.executable, "-c", _PROGRAM],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_second_process_compiles_nothing(tmp_path):
    env = dict(os.environ, JAXPEND_CACHE_DIR=str(tmp_path / "xla"), JAX_PLATFORMS="cpu")
    first = _run(env)
    second = _run(env)
    assert first["path"] == str(tmp_path / "xla")
    # Created for this user alone: the next run executes what is in it.
    assert stat.S_IMODE(os.stat(tmp_path / "xla").st_mode) == 0o700
    assert first["compiles"] >= 1 and first["cache_hits"] == 0
    assert second["compiles"] == 0 and second["cache_hits"] == first["programs"]


def test_cache_dir_can_be_turned_off(monkeypatch, tmp_path):
    monkeypatch.setenv("JAXPEND_CACHE_DIR", "off")
    assert cache_dir() is None
    monkeypatch.delenv("JAXPEND_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert cache_dir() == os.path.join(str(tmp_path), "jaxpend", "xla")


_ENABLE = (
    "import sys; from jaxpend.cli._compile_cache import enable_compile_cache; "
    "print(enable_compile_cache(sys.argv[1]))"
)


def test_a_cache_others_can_write_is_not_used(tmp_path):
    # A directory another user could write to could hold planted programs: refused with
    # one warning line saying why, and the command runs without a cache.
    shared = tmp_path / "shared"
    shared.mkdir()
    for mode, who in ((0o770, "its group"), (0o707, "others")):
        shared.chmod(mode)
        done = subprocess.run(
            [sys.executable, "-c", _ENABLE, str(shared)],
            capture_output=True,
            text=True,
            timeout=60,
            check=True,
        )
        assert done.stdout.strip() == "None"
        (line,) = done.stderr.strip().splitlines()
        assert line.startswith("jaxpend: warning: not using the compilation cache"), line
        assert f"writable by {who}" in line and "chmod 700" in line, line
    shared.chmod(0o700)
    done = subprocess.run(
        [sys.executable, "-c", _ENABLE, str(shared)], capture_output=True, text=True, check=True
    )
    assert done.stdout.strip() == str(shared) and done.stderr == ""
