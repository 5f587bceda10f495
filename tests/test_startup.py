"""Start-up: help and argument errors answer without importing JAX, and `import jaxpend`
imports nothing heavy until a name is used."""

import json
import subprocess
import sys

import numpy as np
from helpers import cli_env

# Each command line in one process, in turn, its stderr caught on its own; what is
# imported is read after each. Nothing is unloaded between them, so the first line that
# imports something heavy is the one reported, and every later one would fail too.
PROBES = """
import contextlib, io, json, sys
from jaxpend.cli import main
for argv in json.loads(sys.argv[1]):
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exit:
            code = exit.code
    heavy = [m for m in ("jax", "equinox", "diffrax", "optimistix", "lineax") if m in sys.modules]
    print(json.dumps({"code": code, "heavy": heavy, "stderr": err.getvalue()}))
"""

# The one simulate of this file's command lines, so that only the first compiles it (the
# session's compilation cache): 3000 members, for the JSON larger than a pipe holds.
SIMULATE = ["simulate", "--A", "1.3:1.4:3000", "--t1", "5", "--n-save", "4"]

ANSWERED_WITHOUT_JAX = [
    (["--help"], 0),
    (["bifurcation", "--model", "duffing", "--help"], 0),
    (["lyapunov-map", "--help"], 0),
    (["bifurcation", "--A", "1.3"], 2),  # no swept flag
    (["period-map", "--model", "vanderpol", "--omega", "-1:1:3", "--A", "0:1:2"], 2),
    (["simulate", "--t1", "nan"], 2),
    (["bifurcation", "--model", "duffing", "--A", "1:2:3"], 2),  # not Duffing's flag
    (["basins", "--theta0", "-1:1:3", "--A", "1:2:3"], 2),
]


def _probes(argvs):
    """[{code, heavy, stderr}] of each command line, run in turn in one fresh process
    with this session's compilation cache (which changes nothing that is imported)."""
    done = subprocess.run(
        [sys.executable, "-c", PROBES, json.dumps(argvs)],
        capture_output=True,
        text=True,
        env=cli_env(),
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    answers = [json.loads(line) for line in done.stdout.splitlines()]
    assert len(answers) == len(argvs), done.stdout
    return answers


def test_help_and_argument_errors_import_no_jax():
    answers = _probes([argv for argv, _ in ANSWERED_WITHOUT_JAX])
    for (argv, expected), answer in zip(ANSWERED_WITHOUT_JAX, answers, strict=True):
        assert answer["code"] == expected, (argv, answer["stderr"])
        assert answer["heavy"] == [], f"{argv} imported {answer['heavy']}"
        if expected == 2:
            stderr = answer["stderr"]
            assert stderr.count("\n") == 1 and "Traceback" not in stderr, (argv, stderr)


def test_import_jaxpend_is_lazy_and_switches_on_float64():
    code = (
        "import sys, jaxpend; assert 'jax' not in sys.modules; "
        "import jax.numpy as jnp; print(jnp.zeros(1).dtype, jaxpend.Duffing.__name__)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["float64", "Duffing"]


def test_the_catalog_reads_what_the_classes_say():
    """The CLI's flags come from the model files read without importing them; they must
    be exactly what the imported classes declare."""
    import dataclasses

    from jaxpend.models._base import parameter_names
    from jaxpend.models._catalog import BUILT_IN, model_class, model_info

    for name in BUILT_IN:
        info, cls = model_info(name), model_class(name)
        fields = {f.name: f.default for f in dataclasses.fields(cls)}
        assert info.class_name == cls.__name__
        assert info.parameters == {p: float(fields[p]) for p in parameter_names(cls)}
        assert info.state_names == cls.state_names
        assert info.initial_state == tuple(cls.initial_state)
        assert info.angles == cls.angles and info.positive == cls.positive
        assert info.units == cls.units


def test_simulate_at_default_settings_imports_no_diffrax(tmp_path):
    """The default path (constant steps, Dopri8) needs none of diffrax, optimistix or
    lineax; an adaptive run, after it in the same process, does (its controller is
    diffrax's). What is imported does not depend on the batch, so the adaptive run,
    which compiles and runs `diffeqsolve` for every member, has two."""
    out = str(tmp_path / "s.npz")
    default = [*SIMULATE, "--out", out]
    adaptive = ["simulate", "--A", "1.3:1.4:2", "--t1", "5", "--n-save", "4", "--rtol", "1e-8"]
    first, adaptive = _probes([default, [*adaptive, "--out", str(tmp_path / "a.npz")]])
    assert first["code"] == 0, first["stderr"]
    heavy = first["heavy"]
    assert "jax" in heavy and "diffrax" not in heavy and "optimistix" not in heavy, heavy
    assert "lineax" not in heavy
    assert adaptive["code"] == 0, adaptive["stderr"]
    assert "diffrax" in adaptive["heavy"]


def test_the_command_exits_quickly_with_its_output_and_files_complete(tmp_path):
    """`python -m jaxpend` as a user runs it: what the command prints and writes is all
    there when the process has ended, with the right exit status."""
    out = tmp_path / "s.npz"
    command = [sys.executable, "-m", "jaxpend", *SIMULATE]
    done = subprocess.run(
        [*command, "--out", str(out), "--json"],
        capture_output=True,
        text=True,
        env=cli_env(),
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["grid_shape"] == [3000]
    with np.load(out) as data:
        assert data["ys"].shape == (3000, 4, 2) and np.all(np.isfinite(data["ys"]))
    bad = subprocess.run(
        [sys.executable, "-m", "jaxpend", "bifurcation", "--A", "1.3"],
        capture_output=True,
        text=True,
        env=cli_env(),
        timeout=60,
    )
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1
    assert (
        subprocess.run(
            [sys.executable, "-m", "jaxpend", "--help"], capture_output=True, env=cli_env()
        ).returncode
        == 0
    )


def test_a_reader_that_goes_away_ends_the_command_silently(tmp_path):
    """`jaxpend simulate ... --json | head -c 10`: the file is written, and the closed
    pipe is no error to report (exit 141, as SIGPIPE would end a tool; no message)."""
    out = tmp_path / "s.npz"
    # 3000 members: the JSON (their A values) is larger than a pipe holds, so the
    # command is still writing when the reader leaves.
    command = [sys.executable, "-m", "jaxpend", *SIMULATE]
    reader = subprocess.Popen(
        [*command, "--out", str(out), "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=cli_env(),
    )
    reader.stdout.read(10)
    reader.stdout.close()  # the reader goes away before the JSON is all written
    assert reader.wait(timeout=120) == 141
    assert reader.stderr.read() == b""
    with np.load(out) as data:
        assert data["ys"].shape == (3000, 4, 2)
