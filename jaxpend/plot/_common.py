"""What every figure module shares: a headless pyplot, cell edges for maps and the
categorical palette."""

import numpy as np

__all__ = ["pyplot", "edges", "PALETTE"]

# seaborn's "deep" palette: one colour per category (attractor, period), in this order in
# every figure, so that the first attractor has the same colour in each.
PALETTE = (
    "#4c72b0",
    "#dd8452",
    "#55a868",
    "#c44e52",
    "#8172b3",
    "#937860",
    "#da8bc3",
    "#ccb974",
    "#64b5cd",
    "#8c8c8c",
)


def pyplot():
    """matplotlib's pyplot on the Agg backend (figures are written to files, never shown)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def edges(values):
    """Cell edges around grid values (midpoints, extrapolated at the ends), for pcolormesh."""
    values = np.asarray(values, dtype=float)
    if values.size == 1:
        return np.array([values[0] - 0.5, values[0] + 0.5])
    middle = 0.5 * (values[1:] + values[:-1])
    return np.concatenate([[2 * values[0] - middle[0]], middle, [2 * values[-1] - middle[-1]]])
