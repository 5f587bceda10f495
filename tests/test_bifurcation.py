"""End-to-end CLI runs of bifurcation, period-map and basins: the npz they write, the
library's numbers, and the figures drawn from them. (Their bad input is refused as every
command's: tests/test_cli_errors.py.)

The small runs use the shapes of test_sweep.py and test_basins.py (16 points, transient
200, samples 64) so the compiled kernels are shared within a pytest process.
"""

import numpy as np
import pytest
from helpers import PNG_SIGNATURE, drawn_figures, line_data

from jaxpend import bifurcation, period_map
from jaxpend.cli import main

SMALL = ["--transient", "200", "--samples", "64", "--quiet"]


def _drawn(path, figures):
    """The Figure that was saved as `path`, which is a PNG file."""
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    return figures[path.name]


def _cells(mesh, shape):
    """A pcolormesh's cell values, rows along its y axis: shape (len y, len x)."""
    return np.asarray(mesh.get_array()).reshape(shape)


def test_bifurcation_cli_writes_npz_and_figure(tmp_path, capsys):
    out, png = tmp_path / "bif.npz", tmp_path / "bif.png"
    with drawn_figures() as figures:
        code = main(
            ["bifurcation", "--A", "1.40:1.48:16", *SMALL, "--out", str(out), "--plot", str(png)]
        )
    assert code == 0
    assert "P1" in capsys.readouterr().out
    with np.load(out) as data:
        np.testing.assert_allclose(data["A"], np.linspace(1.40, 1.48, 16))
        assert data["theta"].shape == data["v"].shape == (16, 64)
        assert data["period"].shape == data["rotating"].shape == (16,)
        for name, value in (
            ("g", 10.0),
            ("L", 10.0),
            ("beta", 0.5),
            ("omega", 2 / 3),
            ("theta0", 0.5),
            ("v0", 0.0),
        ):
            assert float(data[name]) == value
        assert np.all((data["theta"] >= -np.pi) & (data["theta"] < np.pi))
        # The cascade P1 -> P2 -> P4 (the paper's figures 7-9) in order along A.
        period = data["period"][data["period"] > 0]
        assert period[0] == 1 and 2 in period and 4 in period
        assert np.all(np.diff(period[period <= 4]) >= 0)
        # The figure: every sample of theta at its A (top), and the period (bottom; 0,
        # no period, drawn at 1/2 on the log axis) in two lines, periodic and not.
        top, bottom = _drawn(png, figures).axes  # no Lyapunov panel: none was asked for
        (dots,) = line_data(top)
        np.testing.assert_array_equal(dots[:, 0], np.repeat(data["A"], 64))
        np.testing.assert_array_equal(dots[:, 1], data["theta"].ravel())
        periodic, other = line_data(bottom)
        has = data["period"] > 0
        np.testing.assert_array_equal(periodic.T, [data["A"][has], data["period"][has]])
        np.testing.assert_array_equal(other.T, [data["A"][~has], np.full((~has).sum(), 0.5)])


# The period map's colour classes (`jaxpend.plot._maps`): no period, P1-P6, P8, other.
_CLASSES = [0, 1, 2, 3, 4, 5, 6, 8]


def test_period_map_cli(tmp_path):
    out, png = tmp_path / "map.npz", tmp_path / "map.png"
    with drawn_figures() as figures:
        code = main(
            [
                "period-map",
                "--A",
                "1.40:1.48:4",
                "--omega",
                "0.6:0.7:4",
                *SMALL,
                "--out",
                str(out),
                "--plot",
                str(png),
            ]
        )
    assert code == 0
    with np.load(out) as data:
        assert data["period"].shape == data["rotating"].shape == (4, 4)
        assert data["A"].shape == (4,) and data["omega"].shape == (4,)
        assert "theta" not in data.files  # a map keeps no samples: memory grid x 1
        period, winding = data["period"], data["winding"]
    # The figure: the period's class in each (A, omega) cell, A across, and the motion
    # (0 none, 1 oscillating, 2 rotating with winding > 0, 3 with winding < 0).
    periods, motion = _drawn(png, figures).axes[:2]
    codes = np.array([[_CLASSES.index(p) if p in _CLASSES else 8 for p in row] for row in period])
    np.testing.assert_array_equal(_cells(periods.collections[0], (4, 4)), codes.T)
    moving = np.where(period == 0, 0, np.where(winding == 0, 1, np.where(winding > 0, 2, 3)))
    np.testing.assert_array_equal(_cells(motion.collections[0], (4, 4)), moving.T)
    # The API gives the same numbers (the CLI is a thin layer over it).
    api = period_map(
        A=np.linspace(1.40, 1.48, 4), omega=np.linspace(0.6, 0.7, 4), transient=200, samples=64
    )
    with np.load(out) as data:
        np.testing.assert_array_equal(api.period, data["period"])


def test_basins_cli(tmp_path, capsys):
    out, png = tmp_path / "basins.npz", tmp_path / "basins.png"
    with drawn_figures() as figures:
        code = main(
            [
                "basins",
                "--theta0",
                "-3:3:4",
                "--v0",
                "-2:2:4",
                "--A",
                "1.35",
                *SMALL,
                "--out",
                str(out),
                "--plot",
                str(png),
            ]
        )
    assert code == 0
    text = capsys.readouterr().out
    assert "winding +1" in text and "winding -1" in text
    with np.load(out) as data:
        assert data["label"].shape == (4, 4)
        assert sorted(data["attractor_winding"].tolist()) == [-1, 1]
        label = data["label"]
    # The figure: each start's attractor label in its (theta0, v0) cell, theta0 across.
    (ax,) = _drawn(png, figures).axes
    np.testing.assert_array_equal(_cells(ax.collections[0], (4, 4)), label.T)


def test_api_checks_its_arguments():
    with pytest.raises(ValueError, match="exactly one swept parameter"):
        bifurcation(A=np.linspace(1, 2, 3), omega=np.linspace(0.5, 0.7, 3))
    with pytest.raises(ValueError, match="samples must be an integer >= 2, got 1"):
        bifurcation(A=np.linspace(1, 2, 3), samples=1)
    with pytest.raises(ValueError, match="transient must be an integer >= 0, got -5"):
        bifurcation(A=np.linspace(1, 2, 3), transient=-5)
    with pytest.raises(ValueError, match="unknown parameter 'gamma'"):
        bifurcation(gamma=np.linspace(1, 2, 3))
