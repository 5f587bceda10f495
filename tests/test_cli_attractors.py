"""`jaxpend attractors` and `jaxpend basins --measures` on the command line: bad input
exits 2 with one line naming the flag, before any work; small runs print the JSON the
issue specifies. The runs share their compiled segments with tests/test_attractors.py
and tests/test_attractor_continuation.py (the same settings and batch)."""

import json

import numpy as np
import pytest

from jaxpend.cli import main

SMALL = ["--batch", "64", "--cells", "16", "--recurrences", "50", "--quiet"]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--theta0", "1:1", "--samples", "5"], "--theta0 1:1 is an empty box"),
        (["--theta0", "-1:1"], "give --samples N"),
        (["--samples", "5"], "--samples needs a box"),
        (["--theta0", "-1:1", "--v0", "-1:1:3", "--samples", "5"], "not both"),
        (
            ["--A", "1:2", "--theta0", "-1:1", "--samples", "5"],
            "--A: got 1:2, a box (START:STOP), which only initial states take",
        ),
        (["--A", "1:2:3", "--omega", "1,2", "--beta", "1,2"], "one or two parameter ranges"),
        (["--box", "w=0:1"], "no state component"),
        (["--box", "v=0"], "expected NAME=LO:HI"),
        (["--threshold", "-1"], "--threshold must be > 0"),
        (["--tol", "-1"], "--tol"),
        (["--measures", "--theta0", "-1:1", "--samples", "4"], "--measures needs a grid"),
        (["--omega", "-1"], "--omega must be > 0"),
    ],
)
def test_bad_input_exits_2_naming_the_flag(argv, message, capsys):
    try:
        code = main(["attractors", *argv])
    except SystemExit as exit:  # argparse's own refusals
        code = exit.code
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_a_grid_prints_the_attractors_json(tmp_path, capsys):
    out = tmp_path / "a.npz"
    argv = ["attractors", "--A", "1.35", "--theta0", "-3:3:8", "--v0", "-2.5:2.5:8", *SMALL]
    assert main([*argv, "--json", "--out", str(out), "--measures"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert {"attractors", "unsettled", "diverged", "measures"} <= set(summary)
    first = summary["attractors"][0]
    assert {"id", "kind", "period", "winding", "fraction", "fraction_error", "points"} <= set(first)
    assert sorted(a["winding"] for a in summary["attractors"]) == [-1, 1]
    assert summary["measures"]["wada"]["basins"] == 2
    data = np.load(out)
    assert data["label"].shape == (8, 8) and set(np.unique(data["label"])) == {1, 2}


def test_a_continuation_prints_one_entry_per_value(capsys):
    argv = [
        "attractors", "--model", "duffing", "--delta", "0.15", "--alpha", "-1", "--beta",
        "1", "--omega", "1", "--gamma", "0.15,0.2,0.34", "--x0", "-2.2:2.2", "--v0",
        "-2.2:2.2", "--samples", "64", "--threshold", "0.5", "--json", *SMALL,
    ]  # fmt: skip
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert len(summary["continuation"]) == 3
    assert [len(e["attractors"]) for e in summary["continuation"]] == [2, 2, 1]
    assert {e["kind"] for e in summary["events"]} == {"birth", "death"}


def test_basins_measures_json(tmp_path, capsys):
    # The grid and settings of tests/test_basins.py (one compile for both).
    argv = [
        "basins", "--theta0", "-3:3:4", "--v0", "-2:2:4", "--A", "1.35", "--transient",
        "200", "--samples", "64", "--quiet", "--out", str(tmp_path / "b.npz"),
    ]  # fmt: skip
    assert main([*argv, "--measures", "--json"]) == 0
    measures = json.loads(capsys.readouterr().out)["measures"]
    assert set(measures) == {
        "basin_entropy", "boundary_basin_entropy", "box", "fractal", "uncertainty_exponent",
        "boundary_dimension", "wada",
    }  # fmt: skip
    assert measures["wada"]["wada"] is False  # two basins cannot be Wada
    assert main([*argv, "--measures"]) == 0
    text = capsys.readouterr().out
    assert "basin entropy Sb" in text and "fractal test" in text and "Wada" in text
