"""What every figure module shares: a headless pyplot, cell edges for maps, the plane of
a grid of initial states and the categorical palette."""

import numpy as np

__all__ = ["pyplot", "edges", "initial_state_plane", "PALETTE"]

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


def initial_state_plane(axes: dict, state_names, labels):
    """(x name, y name, x values, y values, labels (len x, len y)) of labels on a grid of
    two initial-state components (`axes`, named `theta0`, `v0`, ...), the state's first
    component horizontal whatever the order the axes were given in."""
    names = list(axes)
    order = [f"{n}0" for n in state_names if f"{n}0" in names]
    labels = np.asarray(labels)
    if names != order:
        labels = labels.T
    x_name, y_name = order
    return x_name, y_name, axes[x_name], axes[y_name], labels
