"""The bad-input contract of the command line, in one place, for every subcommand: exit
status 2, exactly one line on stderr naming the flag and the value given (or what is
wrong with the command line), no traceback, nothing on stdout, and nothing computed: no
kernel compiled, no file written.

The tables run `jaxpend.cli.main` in this process (`helpers.run_cli`: argparse's own
errors raise SystemExit(2), `main` returns 2 for the rest), each in an empty working
directory, so that a default output name would be seen too. A few command lines also run
as real processes, to see the actual stderr of `python -m jaxpend` (warnings included).
"""

import argparse
import ast
import functools
import pathlib
import re

import jax.monitoring
import pytest
from helpers import run_cli, run_cli_process

import jaxpend
from jaxpend._core.memory import format_bytes
from jaxpend.cli import build_parser

# The names of every function jaxpend defines: a compiled program named after one of
# them (jit(_apply), jit(_stroboscope), jit(_solve_batched), ...) is real work. Eager
# single-primitive programs (jit(stage), from building a model's parameter arrays) are
# not, so they are allowed.
# Read when a test first needs them (parsing the package takes a second, which every
# test process would otherwise pay when it collects this file).
_PACKAGE = pathlib.Path(jaxpend.__file__).parent


@functools.cache
def _jaxpend_functions() -> frozenset:
    return frozenset(
        node.name
        for path in _PACKAGE.rglob("*.py")
        for node in ast.walk(ast.parse(path.read_text()))
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
    )


_COMPILED: list[str] = []


def _on_duration(event, duration, fun_name=None, **kwargs):
    if event == "/jax/core/compile/backend_compile_duration":
        _COMPILED.append(str(fun_name))


jax.monitoring.register_event_duration_secs_listener(_on_duration)


def _expensive(names):
    inner = (re.fullmatch(r"(?:jit|pjit)\((.*)\)", name) for name in names)
    return [name for name, m in zip(names, inner) if m and m.group(1) in _jaxpend_functions()]


# Valid arguments for each subcommand (tiny, so that a missed check would be visible
# as compiled work rather than as a long run); OUT is replaced by a temporary path.
BASE = {
    "paper": ["--out", "OUT/figures"],
    "simulate": ["--t1", "5", "--n-save", "3", "--out", "OUT/s.npz"],
    "bifurcation": ["--A", "1.3:1.4:3", "--quiet", "--out", "OUT/b.npz"],
    "period-map": ["--A", "1.3:1.4:3", "--omega", "0.6:0.7:2", "--quiet", "--out", "OUT/p.npz"],
    "basins": ["--theta0", "-1:1:2", "--v0", "-1:1:2", "--quiet", "--out", "OUT/b.npz"],
    "lyapunov": ["--out", "OUT/l.npz"],
    "lyapunov-map": ["--A", "1.3:1.4:2", "--omega", "0.6:0.7:2", "--quiet", "--out", "OUT/m.npz"],
    "bench": ["--n", "2"],
    "orbits": ["--A", "1.35", "--max-period", "1", "--seeds", "4", "--out", "OUT/o.npz"],
    "continue": ["--A", "1.40:1.44", "--max-points", "3", "--out", "OUT/b.npz"],
    "cascade": ["--A", "1.40:1.41", "--levels", "1", "--out", "OUT/c.npz"],
    "attractors": ["--theta0", "-1:1:2", "--v0", "-1:1:2", "--quiet", "--out", "OUT/a.npz"],
    "explore": [],  # only refused flags: a valid one would start the server
}

# (flag, value, text the message must contain: the value, or its offending item).
NUMBERS = [
    ("--beta", "nan", "nan"),
    ("--beta", "inf", "inf"),
    ("--beta", "-inf", "-inf"),
    ("--beta", "1,nan", "nan"),
]
RANGES = [
    ("--beta", "0:1:0", "0:1:0"),
    ("--beta", "0:1:-3", "-3"),
    ("--beta", "0:1:2.5", "2.5"),
    ("--beta", "0:x:3", "x"),
    ("--beta", "a:1:3", "a"),
    ("--beta", "0:1:", "0:1:"),
    ("--beta", "1:2", "1:2"),
    ("--beta", "1:2:3:4", "1:2:3:4"),
]
EMPTY = [
    ("--beta", "", "''"),
    ("--beta", " ", "''"),
    ("--beta", "1,", "'1,'"),
    ("--beta", ",", "','"),
]
POSITIVE = [
    ("--L", "0", "0"),
    ("--L", "-1", "-1"),
    ("--L", "1,0", "0"),
    ("--g", "0", "0"),
    ("--g", "-1:1:3", "-1"),
    ("--omega", "0", "0"),
    ("--omega", "-0.5", "-0.5"),
]
PRECISION = [("--precision", "float16", "float16"), ("--precision", "x64", "x64")]
UNWRITABLE_FILE = [
    ("--out", "/proc/version/x.npz", "/proc/version/x.npz"),
    ("--out", "/etc/hostname/x.npz", "/etc/hostname/x.npz"),
]
SWEEP = [
    ("--samples", "0", "0"),
    ("--samples", "1", "1"),
    ("--samples", "x", "x"),
    ("--transient", "-1", "-1"),
    ("--transient", "1.5", "1.5"),
    ("--chunk-size", "0", "0"),
    ("--chunk-size", "-5", "-5"),
    *UNWRITABLE_FILE,
    ("--plot", "/proc/version/x.png", "/proc/version/x.png"),
    ("--checkpoint", "/proc/version/ck", "/proc/version/ck"),
    ("--checkpoint", "/etc/hostname", "/etc/hostname"),
]
PARAMETERS = NUMBERS + RANGES + EMPTY + POSITIVE + PRECISION

CASES = {
    "paper": PARAMETERS
    + [
        ("--samples", "0", "0"),
        ("--transient", "-1", "-1"),
        ("--out", "/proc/version/figures", "/proc/version/figures"),
        ("--out", "/etc/hostname", "/etc/hostname"),
    ],
    "simulate": PARAMETERS
    + UNWRITABLE_FILE
    + [
        ("--n-save", "1", "1"),
        ("--n-save", "0", "0"),
        ("--t1", "inf", "inf"),
        ("--t0", "nan", "nan"),
        ("--t1", "-5", "-5"),
        ("--t1", "1e300", "1e+300"),
        ("--rtol", "-1", "-1"),
        ("--atol", "nan", "nan"),
        ("--steps-per-period", "0", "0"),
        ("--out", "/tmp", "/tmp"),
    ],
    "bifurcation": PARAMETERS + SWEEP,
    "period-map": PARAMETERS + SWEEP,
    "basins": PARAMETERS + SWEEP,
    "lyapunov": PARAMETERS
    + UNWRITABLE_FILE
    + [
        ("--periods", "0", "0"),
        ("--periods", "1", "1"),
        ("--transient", "-1", "-1"),
        ("--method", "foo", "foo"),
        ("--steps-per-period", "0", "0"),
    ],
    "lyapunov-map": PARAMETERS
    + SWEEP
    + [
        ("--periods", "0", "0"),
        ("--periods", "1", "1"),
        ("--steps-per-period", "0", "0"),
    ],
    # Initial states as a grid or a box (START:STOP) with --samples; parameters as
    # numbers or ranges (a continuation).
    "attractors": PARAMETERS
    + UNWRITABLE_FILE
    + [
        ("--samples", "0", "0"),
        ("--threshold", "0", "0"),
        ("--threshold", "-1", "-1"),
        ("--max-period", "0", "0"),
        ("--plot", "/proc/version/x.png", "/proc/version/x.png"),
    ],
    "explore": [("--port", "x", "x"), ("--port", "70000", "70000"), ("--port", "-1", "-1")],
    "bench": PRECISION
    + [
        ("--n", "0", "0"),
        ("--repeats", "0", "0"),
        ("--odeint-subset", "0", "0"),
        ("--steps-per-period", "0", "0"),
    ],
    # Periodic orbits (docs/orbits.md): float64 only; continue and cascade take one
    # START:STOP flag, so a second one (--beta 1:2 in RANGES) is refused too.
    "orbits": PARAMETERS
    + UNWRITABLE_FILE
    + [
        ("--precision", "float32", "float32"),
        ("--max-period", "0", "0"),
        ("--seeds", "0", "0"),
        ("--tol", "-1", "-1"),
        ("--A", "1:2:3", "got 3"),
    ],
    "continue": PARAMETERS
    + UNWRITABLE_FILE
    + [
        ("--precision", "float32", "float32"),
        ("--period", "0", "0"),
        ("--max-points", "1", "1"),
        ("--plot", "/proc/version/x.png", "/proc/version/x.png"),
        ("--zoom", "1,2,3", "1,2,3"),
        ("--omega", "0.6:0.7:3", "--omega"),
    ],
    "cascade": PARAMETERS
    + UNWRITABLE_FILE
    + [
        ("--precision", "float32", "float32"),
        ("--levels", "0", "0"),
        ("--plot", "/proc/version/x.png", "/proc/version/x.png"),
        ("--theta0", "0:1:3", "--theta0"),
    ],
}
# Words with which every message says what is allowed (or why the value cannot be).
ALLOWED = re.compile(
    r"allowed|must|expected|choose from|cannot write|is a directory|"
    r"not a directory|is not finite|is not a number"
)


def test_every_subcommand_is_in_the_table():
    (subparsers,) = [
        a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)
    ]
    assert sorted(CASES) == sorted(subparsers.choices)


def test_the_compile_guard_sees_real_work():
    # The guard below must not be vacuous: a jaxpend kernel compiled now is reported.
    import jax.numpy as jnp

    from jaxpend._analysis.periods import _rotation_number

    _COMPILED.clear()
    _rotation_number(jnp.zeros((3, 5), jnp.int32), jnp.zeros(3, jnp.int32) + 7)
    assert _expensive(_COMPILED) == ["jit(_rotation_number)"], _COMPILED


def _refused(argv, directory, *, prefix=None) -> str:
    """Run `argv` in the empty `directory`; assert the whole contract; return the line."""
    _COMPILED.clear()
    ran = run_cli(argv)
    assert ran.status == 2, ran
    assert len(ran.lines) == 1, ran.err
    line = ran.lines[0]
    assert line.startswith(prefix or f"jaxpend {argv[0]}: error: "), line
    assert "Traceback" not in ran.err and ran.out == "", ran
    # Refused before any work: no kernel compiled, nothing written.
    assert _expensive(_COMPILED) == [], _COMPILED
    assert list(directory.iterdir()) == []
    return line


@pytest.fixture
def empty(tmp_path, monkeypatch):
    """An empty working directory, the only place a refused command could write."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize(
    "command,flag,value,needle",
    [
        (command, flag, value, needle)
        for command, cases in CASES.items()
        for flag, value, needle in cases
    ],
)
def test_bad_input_exit_2_one_line_naming_the_flag(command, flag, value, needle, empty):
    base = [arg.replace("OUT", str(empty)) for arg in BASE[command]]
    line = _refused([command, *base, f"{flag}={value}"], empty)
    assert flag in line and needle in line and ALLOWED.search(line), line


HUGE = "99999999999999"
# Refusals with a message of their own, beyond one flag's value: (command line, the
# words its one line must say). The same contract as the table above.
MESSAGES = [
    # What a sweep command sweeps: how many parameters, and which.
    (["bifurcation", "--transient", "200"], ["exactly one swept parameter", "got 0"]),
    (["bifurcation", "--A", "1:2:3", "--omega", "0.5:0.7:3"], ["exactly one swept parameter"]),
    (["period-map", "--A", "1:2:3"], ["exactly two swept parameters"]),
    (["basins", "--theta0", "-1:1:3", "--A", "1:2:3"], ["two of theta0, v0 swept"]),
    (["lyapunov-map", "--A", "1:2:2", "--plot", "m.png"], ["exactly --A and --omega", "--plot"]),
    (
        ["lyapunov", "--A", "1.35,1.5", "--method", "two-trajectory"],
        ["--method two-trajectory takes one point", "--method tangent"],
    ),
    (["lyapunov", "--method", "two-trajectory", "--d0", "1"], ["--d0 must be in", "1.0"]),
    # Values, in the words that say what is allowed.
    (["bifurcation", "--A", "1:2:0"], ["--A", "NUM must be an integer >= 1"]),
    (["bifurcation", "--A", "1:nan:3"], ["--A", "'nan' is not finite"]),
    (["orbits", "--A", "one"], ["--A", "'one' in 'one' is not a number", "allowed:"]),
    (["explore", "--port", "70000"], ["--port", "0..65535", "70000"]),
    (
        ["basins", "--theta0", "-1:1:4", "--v0", "-1:1:4", "--measures", "--out", "b.zarr"],
        ["--measures", "chunk by chunk", "allowed: an .npz or .nc --out"],
    ),
    (["paper", "--omega", "0.5,0.6"], ["--omega", "one value per parameter", "got 2 values"]),
    (["paper", "--samples", "10"], ["--samples", ">= 128", "got 10"]),
    # The continued parameter: one START:STOP flag, of a model parameter.
    (["continue", "--A", "1.4"], ["START:STOP", "got none"]),
    (["continue", "--A", "1.4:1.4"], ["--A", "START and STOP must differ", "'1.4:1.4'"]),
    (["continue", "--theta0", "0:1"], ["--theta0", "only a model parameter can be continued"]),
    (
        ["cascade", "--A", "1.40:1.48", "--omega", "0.6:0.7:3", "--g", "9:10:2"],
        ["--omega, --g", "at most 1 grid flag"],
    ),
    (["cascade", "--A", "1.40:1.48", "--zoom", "1,2,3"], ["--zoom", "four numbers", "'1,2,3'"]),
    # Work no machine could finish in a year, refused up front (jaxpend._core.run_time).
    (["lyapunov", "--A", "1.5", "--periods", HUGE], ["years", "--periods", "--force"]),
    (
        ["lyapunov", "--method", "two-trajectory", "--transient", HUGE],
        ["years", "--transient", "--force"],
    ),
    (["bifurcation", "--A", "1.3:1.5:10", "--transient", HUGE], ["years", "--transient"]),
    # 10^6 members x 10^12 periods: refused by throughput, not by the sequential steps.
    (
        ["lyapunov-map", "--A", "1:2:1000", "--omega", "0.5:0.7:1000", "--periods", "999999999999"],
        ["years", "--periods", "--force"],
    ),
    # The plot's file is probed before the work: root may "access" /proc for writing
    # (os.access says yes), but creating a file there fails.
    (["bifurcation", "--A", "1.3:1.5:3", "--plot", "/proc/x.png"], ["--plot: cannot write"]),
]


@pytest.mark.parametrize("argv,words", MESSAGES, ids=[" ".join(a)[:40] for a, _ in MESSAGES])
def test_refusal_says_what_is_wrong(argv, words, empty):
    line = _refused(argv, empty)
    for word in words:
        assert word in line, line


# simulate's result is members x n_save x (theta, v) float64, held twice at its peak.
def _simulate_bytes(members, n_save):
    return format_bytes(2 * members * n_save * 2 * 8)


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["simulate", "--A", "0:1:10000000"], _simulate_bytes(10**7, 20000)),
        (
            ["simulate", "--A", "0:1:1000", "--omega", "0.5:1:1000", "--n-save", "10000000"],
            _simulate_bytes(10**6, 10**7),
        ),
        # bifurcation keeps (theta, v) samples per point: 10^7 x 10^5 x 16 B = 14.6 TiB.
        (["bifurcation", "--A", "0:1:10000000", "--samples", "100000", "--quiet"], "14.6 TiB"),
        # A range whose axis alone cannot be built: 10^12 float64 = 7.3 TiB.
        (["period-map", "--A", "0:1:1000000000000", "--omega", "0:1:2"], "7.3 TiB"),
    ],
)
def test_oversize_work_is_refused_up_front(argv, needle, empty):
    line = _refused([*argv, "--out", str(empty / "x.npz")], empty)
    assert f"would need {needle}" in line and "of memory is available" in line, line


@pytest.mark.parametrize(
    "args,status,needle",
    [
        (["bifurcation", "--A", "1:2:3", "--samples", "0"], 2, "--samples"),  # argparse's
        (["simulate", "--A", "0:1:10000000"], 2, "would need"),  # the memory budget
        (["lyapunov", "--A", "1.5", "--periods", HUGE], 2, "years"),  # the time budget
        # Refused: 2 up front, or 1 out of memory, said in its one line.
        (["bench", "--n", HUGE], None, "jaxpend bench: error: "),
    ],
)
def test_real_command_line_prints_one_line(args, status, needle, tmp_path):
    # The real entry point, with the compilation cache off, as a user's first run.
    result = run_cli_process(args, cwd=tmp_path, cache=False, timeout=120)
    lines = result.stderr.strip().splitlines()
    assert result.returncode in ((status,) if status else (1, 2)), result.stderr
    assert len(lines) == 1 and needle in lines[0], result.stderr
    assert "Traceback" not in result.stderr and result.stdout == ""
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "argv,flag,model,own",
    [
        (["bifurcation", "--gamma", "0.2:0.6:3", "--theta0", "1"], "--theta0", "duffing", "--x0"),
        (["simulate", "--g=9"], "--g", "vanderpol", "--mu"),
        (["basins", "--x0", "-1:1:2", "--v0", "-1:1:2", "--A", "1"], "--A", "duffing", "--gamma"),
        (["lyapunov", "--gamma", "1"], "--gamma", "parametric", "--a"),
        (
            ["lyapunov-map", "--mu", "1:2:2", "--omega", "1:2:2", "--L", "1"],
            "--L",
            "vanderpol",
            "--mu",
        ),
    ],
)
def test_a_flag_of_another_model_names_the_models_own_flags(argv, flag, model, own, empty):
    argv = [argv[0], "--model", model, *argv[1:], "--out", str(empty / "x.npz")]
    # This message is the parser's, before the command is known: "jaxpend: error:".
    line = _refused(argv, empty, prefix="jaxpend: error: ")
    assert f"{flag} is not a flag of --model {model}" in line, line
    # The message lists the chosen model's flags, so the user sees what to write.
    assert "the model's flags are" in line and f"{own}," in line + ",", line
