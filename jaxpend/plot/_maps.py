"""Categorical maps: the period over a parameter plane, and basins of attraction."""

import numpy as np

from .._core.errors import InputError
from ._common import PALETTE, edges, initial_state_plane, pyplot
from ._orbit_diagram import AXIS_LABELS

__all__ = ["plot_period_map", "plot_basins"]


def _categorical(ax, x, y, codes, names, colours, *, title):
    """pcolormesh of integer category codes (shape (len x, len y)) with a legend."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    cmap = ListedColormap(colours)
    norm = BoundaryNorm(np.arange(len(colours) + 1) - 0.5, len(colours))
    ax.pcolormesh(
        edges(x), edges(y), codes.T, cmap=cmap, norm=norm, shading="flat", rasterized=True
    )
    present = np.unique(codes)
    handles = [Patch(color=colours[k], label=names[k]) for k in present]
    ax.legend(
        handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0
    )
    ax.set_title(title, fontsize=9)


def plot_period_map(result, path: str) -> None:
    """Two panels over the plane of `result`'s two axes (first axis horizontal): the
    detected period (categorical; 'none' for chaotic, quasi-periodic or unsettled, '>8'
    grouped), and the motion (oscillating, rotating with each winding sign, none)."""
    if len(result.axes) != 2:
        raise InputError(f"plot_period_map needs two axes, got {list(result.axes)}")
    plt = pyplot()
    (x_name, x), (y_name, y) = result.axes.items()
    period = np.asarray(result.period)
    classes = [0, 1, 2, 3, 4, 5, 6, 8]  # then 'other'
    codes = np.full(period.shape, len(classes))
    for k, p in enumerate(classes):
        codes[period == p] = k
    names = ["none"] + [f"P{p}" for p in classes[1:]] + ["other P"]
    colours = ["#202020", *PALETTE[:8]]
    winding = np.asarray(result.winding)
    motion = np.where(period == 0, 0, np.where(winding == 0, 1, np.where(winding > 0, 2, 3)))
    has_lyapunov = result.lambda_max is not None
    # The rotation panel only means something for a model with an angle.
    has_rotation = bool(result.angles)
    panels = 1 + has_rotation + has_lyapunov
    fig, axes = plt.subplots(1, panels, figsize=(6 * panels, 4.8), dpi=120, squeeze=False)
    axes = list(axes[0])
    _categorical(axes[0], x, y, codes, names, colours, title="detected period")
    if has_rotation:
        _categorical(
            axes[1],
            x,
            y,
            motion,
            ["none (no period)", "oscillating", "rotating, winding > 0", "rotating, winding < 0"],
            ["#202020", "#8da0cb", "#fc8d62", "#66c2a5"],
            title="rotation",
        )
    if has_lyapunov:
        from matplotlib.colors import TwoSlopeNorm

        lam = np.asarray(result.lambda_max, dtype=float)
        finite = lam[np.isfinite(lam)]
        low = min(float(finite.min()), -1e-3) if finite.size else -1.0
        high = max(float(finite.max()), 1e-3) if finite.size else 1.0
        mesh = axes[-1].pcolormesh(
            edges(x), edges(y), lam.T, cmap="RdBu_r", norm=TwoSlopeNorm(0.0, low, high)
        )
        fig.colorbar(mesh, ax=axes[-1]).set_label(r"$\lambda_1$ (1/s)")
        axes[-1].set_title("largest Lyapunov exponent", fontsize=9)
    for ax in axes:
        ax.set_xlabel(AXIS_LABELS.get(x_name, x_name))
        ax.set_ylabel(AXIS_LABELS.get(y_name, y_name))
    fixed = ", ".join(f"{k}={v:g}" for k, v in result.fixed.items())
    fig.suptitle(
        f"{result.model}: period map, {result.options['samples']} samples after "
        f"{result.options['transient']} drive periods ({fixed})",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_basins(result, path: str, *, max_labels: int = 9) -> None:
    """The basins of `result` (a `Basins`) over its two initial-state axes (the state's
    first component horizontal), one colour per attractor (the largest `max_labels`;
    smaller ones grouped), black where none was found."""
    plt = pyplot()
    orbits = result.orbits
    x_name, y_name, x_values, y_values, labels = initial_state_plane(
        orbits.axes, orbits.state_names, result.labels
    )
    k = len(result.attractor_period)
    shown = min(k, max_labels)
    codes = np.where(labels > shown, shown + 1, labels)
    # Nine colours at most: attractors past the ninth share the grey of the smaller ones.
    colours = ["#202020", *PALETTE[: min(shown, 9)], "#bbbbbb"]
    legend = ["no periodic attractor"]
    for i in range(shown):
        w = int(result.attractor_winding[i])
        legend.append(
            f"P{int(result.attractor_period[i])}, "
            + ("oscillating" if w == 0 else f"winding {w:+d}")
            + f" ({100 * result.attractor_count[i] / labels.size:.0f}%)"
        )
    legend.append("other attractors")
    fig, ax = plt.subplots(figsize=(7.8, 5.2), dpi=120)
    fixed = ", ".join(f"{n}={v:g}" for n, v in orbits.fixed.items())
    _categorical(
        ax, x_values, y_values, codes, legend, colours, title=f"basins of attraction ({fixed})"
    )
    ax.set_xlabel(AXIS_LABELS.get(x_name, x_name))
    ax.set_ylabel(AXIS_LABELS.get(y_name, y_name))
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
