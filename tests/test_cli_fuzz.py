"""Command lines generated from the CLI's own grammar never end in a traceback.

The grammar is read from `jaxpend.cli.build_parser()`: every subcommand, every flag it
defines, its kind (switch, choice, integer, float, model value, path). Hypothesis draws
a command line from it (flags present or absent, repeated, in any order) with values
from three pools:

- valid and cheap (a few drive periods, a grid of 1-3 points), so that a command that
  is accepted actually runs, in well under a second once compiled;
- edge: 0, -1, huge (99999999999999, 1e308), reversed and one-point ranges;
- garbage: NaN, inf, empty, blanks, a 10000-character word, malformed ranges, unicode.

The property: the exit status is 0, 1 or 2; stderr holds no "Traceback"; a failed
command (status != 0) wrote nothing under its output name (status 2: nothing at all).
Huge values must be refused up front (memory or time), not run: that is what keeps
this file fast, and an example that runs for long is itself a failure of the property
(it would make the test time out).

`paper` and `bench` run minutes at their defaults, and `explore` serves until it is
stopped, so their command lines always carry at least one value the grammar refuses
(their valid runs are tested elsewhere: tests/test_paper.py, tests/test_explore_api.py).
Each distinct accepted command compiles once (~7 s on the 2-core CPU), so the examples
are derandomized and few; hypothesis's own shrinking still names a failing case. What a
real process prints for such command lines is in tests/test_cli_errors.py.
"""

import argparse
import os

import pytest
from helpers import run_cli
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from jaxpend.cli import build_parser
from jaxpend.cli._model_flags import OrderedValues

_HUGE = "99999999999999"
_GARBAGE = ["nan", "inf", "-inf", "", " ", "x" * 10000, "1:2", "1,,2", "1e999", "0x10", "１", "--"]
_EDGE = ["0", "-1", _HUGE, "1e308", "-1e308", "1e-320"]
_MODEL_VALUES = ["1.2", "1.2,1.4", "1.4:1.2:3", "1:1:1", "0.5:0.7:2"]
_MODEL_EDGE = ["1:2:0", "1:2:2.5", f"1:2:{_HUGE}", "1,inf", "0:x:3"]


def _subparsers(parser):
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


def _kind(action) -> str:
    if action.nargs == 0:
        return "switch"
    if action.choices is not None:
        return "choice"
    if action.dest in ("out", "plot", "checkpoint"):
        return "path"
    if isinstance(action, OrderedValues):  # model flags (continue's take START:STOP too)
        return "model"
    name = getattr(action.type, "__name__", "")
    if name.startswith("--") and name not in ("--tol",):
        return "int"
    return "float"


def _grammar():
    """{command: [(flag, kind, choices)]} for the default model."""
    grammar = {}
    for command, sub in _subparsers(build_parser()).items():
        flags = []
        for action in sub._actions:
            if not action.option_strings or action.option_strings[0] in ("-h", "--help"):
                continue
            flags.append((action.option_strings[0], _kind(action), action.choices))
        grammar[command] = flags
    return grammar


GRAMMAR = _grammar()
_EXPENSIVE = ("paper", "bench", "explore")
# Cheap settings every command line starts from; drawn flags come after them, so a
# drawn value replaces one (argparse keeps the last) and duplicates are exercised.
_CHEAP = {"--transient": "2", "--samples": "4", "--periods": "4", "--t1": "2", "--n-save": "3"}
# The orbit commands' own sizes: at its defaults (1000 seeds, periods up to 8) `orbits`
# runs for tens of seconds, which is no cheap run.
_CHEAP |= {"--seeds": "4", "--max-period": "1", "--max-points": "3", "--levels": "1"}


def _values(kind, choices, flag, tmp):
    valid = {
        "switch": [None],
        "choice": [str(c) for c in choices or ()],
        "model": _MODEL_VALUES,
        "int": ["2", "4"],
        "float": ["0.001", "2"],
        "path": [os.path.join(tmp, "drawn.npz"), os.path.join(tmp, "sub", "dir.npz")],
    }[kind]
    if flag == "--model":
        valid = ["pendulum"]  # each model is its own compile; the others cost no grammar
    if flag == "--plot":
        valid = []  # drawing imports matplotlib (seconds); tested in the command tests
    edge = {
        "switch": [],
        "choice": ["float16", "no-such-choice"],
        "model": _MODEL_EDGE + _EDGE,
        "path": ["/proc/x.npz", "", tmp, "/proc/version/x"],
    }.get(kind, _EDGE)
    return valid, edge + ([] if kind == "switch" else _GARBAGE)


@st.composite
def command_lines(draw, tmp):
    command = draw(st.sampled_from(sorted(GRAMMAR)))
    flags = GRAMMAR[command]
    words = [command]
    defined = {flag for flag, _, _ in flags}
    for flag, value in _CHEAP.items():
        if flag in defined:
            words += [flag, value]
    if "--out" in defined:
        words += ["--out", os.path.join(tmp, "out.npz")]
    if "--quiet" in defined:
        words.append("--quiet")
    chosen = draw(st.lists(st.sampled_from(flags), max_size=6))  # repeats allowed
    refused = command in _EXPENSIVE
    # One example in five draws valid values only, so that accepted commands run too
    # (a mixed draw of six flags almost always holds one bad value).
    only_valid = not refused and draw(st.integers(0, 4)) == 0
    for flag, kind, choices in chosen:
        valid, bad = _values(kind, choices, flag, tmp)
        pool = valid if (only_valid and valid) else valid + bad if valid else bad
        if kind == "switch":
            words.append(flag)
            continue
        words += [flag, draw(st.sampled_from(pool))]
    if refused and command == "explore":  # its one valued flag is the port
        words += ["--port", draw(st.sampled_from(["nan", "-1", "65536", ""]))]
    elif refused:  # always one value the grammar itself refuses (see the module docstring)
        valued = [(f, k) for f, k, _ in flags if k in ("int", "choice")]
        flag, kind = draw(st.sampled_from(valued))
        words += [flag, "nan" if kind == "int" else "no-such-choice"]
    return words


def _files(root):
    return sorted(
        os.path.relpath(os.path.join(d, f), root) for d, _, files in os.walk(root) for f in files
    )


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("fuzz"))
    old = os.getcwd()
    os.chdir(path)  # a relative path a command line names lands here
    yield path
    os.chdir(old)


def test_grammar_covers_every_subcommand_and_flag_kind():
    # Guard: the walk must see the commands and kinds, or the property tests nothing.
    assert {"simulate", "lyapunov", "bifurcation", "period-map", "basins", "lyapunov-map"} <= set(
        GRAMMAR
    )
    kinds = {kind for flags in GRAMMAR.values() for _, kind, _ in flags}
    assert kinds == {"switch", "choice", "model", "int", "float", "path"}


@settings(
    max_examples=60,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(data=st.data())
def test_no_command_line_ends_in_a_traceback(data, workdir):
    import shutil

    for name in os.listdir(workdir):  # every example starts from an empty directory
        path = os.path.join(workdir, name)
        shutil.rmtree(path) if os.path.isdir(path) else os.remove(path)
    argv = data.draw(command_lines(workdir), label="argv")
    ran = run_cli(argv)
    status, err = ran.status, ran.err
    event(f"{argv[0]} exit {status}")  # --hypothesis-show-statistics: what was exercised
    assert status in (0, 1, 2), (argv, status, err[-2000:])
    assert "Traceback" not in err, (argv, err[-2000:])
    # A failure must name what failed; "internal error" is the catch-all for a bug.
    assert "internal error" not in err, (argv, err[-2000:])
    if status == 2:
        # Bad input is refused before anything is written.
        assert _files(workdir) == [], (argv, _files(workdir), err[-500:])
    elif status == 1:
        # A failed run may keep finished chunks (for --resume), never an output file.
        assert not any(f.endswith(("out.npz", "drawn.npz")) for f in _files(workdir)), argv
    if status != 0:
        lines = [line for line in err.splitlines() if line.startswith("jaxpend")]
        assert lines and "error" in lines[-1], (argv, err[-500:])
