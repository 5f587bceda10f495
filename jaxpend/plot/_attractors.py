"""Figures of attractors found: basins coloured by attractor, and basin fractions over a
parameter with each attractor's properties under them."""

import numpy as np

from .._core.errors import InputError
from ._common import PALETTE, edges, initial_state_plane, pyplot
from ._orbit_diagram import AXIS_LABELS

__all__ = ["plot_attractor_basins", "plot_attractor_samples", "plot_fractions", "PALETTE"]

_UNSETTLED, _DIVERGED = "#d9d9d9", "#202020"


def _name(attractor) -> str:
    if attractor.kind == "periodic":
        text = f"P{attractor.period}"
        if attractor.winding:
            text += f", winding {attractor.winding:+d}"
    else:
        text = attractor.kind
    return f"{attractor.id}: {text} ({100 * attractor.fraction:.1f}%)"


def _colour(k: int) -> str:
    return PALETTE[k % len(PALETTE)]


def _grid(result):
    """(x name, y name, x values, y values, labels (len x, len y)) of a grid result, the
    state's first component horizontal."""
    if result.kind != "grid" or len(result.axes) != 2:
        raise InputError(
            "plot_attractor_basins needs a grid over two initial-state components, got "
            f"{result.kind} initial states with axes {list(result.axes) or 'none'}"
        )
    return initial_state_plane(result.axes, result.state_names, result.labels)


def _same_colours(result, other):
    """Labels of `other` recoloured as `result`'s attractors: each attractor of `other`
    takes the label of `result`'s attractor of the same kind and period nearest to it
    (Hausdorff distance of the section points), a label beyond them if none is."""
    from .._basins.set_distance import hausdorff

    codes = np.asarray(other.labels).copy()
    spare = len(result.attractors) + 1
    for a in other.attractors:
        candidates = [
            (hausdorff(a.points, b.points, result.angles), b.id)
            for b in result.attractors
            if b.kind == a.kind and b.period == a.period
        ]
        best = min(candidates, default=(np.inf, None))
        target = best[1] if best[0] < 0.05 * (1 + np.abs(a.points).max()) else None
        if target is None:
            target, spare = spare, spare + 1
        codes[np.asarray(other.labels) == a.id] = target
    return codes


def plot_attractor_basins(result, path: str, *, zoom=None, points: bool = True) -> None:
    """The basins of a grid `result` (an `Attractors` over two initial-state axes), one
    colour per attractor, light grey unsettled, black diverged; each attractor's section
    points on top (`points`). `zoom`: a second `Attractors` over a smaller box of the
    same plane (computed at its own resolution), drawn beside it in the same colours,
    its box outlined on the first panel (a boundary looked at closer)."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    plt = pyplot()
    x_name, y_name, x, y, labels = _grid(result)
    k = len(result.attractors)
    panels = [(x, y, labels)]
    if zoom is not None:
        zx_name, zy_name, zx, zy, _ = _grid(zoom)
        codes = _same_colours(result, zoom)
        if list(zoom.axes) != [zx_name, zy_name]:
            codes = codes.T
        panels.append((zx, zy, codes))
        k = max(k, int(codes.max()))
    colours = [_DIVERGED, _UNSETTLED] + [_colour(i) for i in range(max(k, 1))]
    cmap = ListedColormap(colours)
    norm = BoundaryNorm(np.arange(len(colours) + 1) - 0.5, len(colours))
    fig, axes = plt.subplots(
        1, len(panels), figsize=(6.2 * len(panels) + 2.2, 5.2), dpi=120, squeeze=False
    )
    axes = list(axes[0])
    for ax, (px, py, codes) in zip(axes, panels):
        # -1 diverged -> 0, 0 unsettled -> 1, label i -> i + 1
        ax.pcolormesh(edges(px), edges(py), (codes + 1).T, cmap=cmap, norm=norm, rasterized=True)
        ax.set_xlabel(AXIS_LABELS.get(x_name, x_name))
        ax.set_ylabel(AXIS_LABELS.get(y_name, y_name))
    if points:
        i, j = result.state_names.index(x_name[:-1]), result.state_names.index(y_name[:-1])
        for a in result.attractors:
            axes[0].plot(
                a.points[:, i], a.points[:, j], "o", ms=3.5, mfc="white",
                mec="black", mew=0.7, ls="none",
            )  # fmt: skip
            axes[0].set_xlim(x.min(), x.max())
            axes[0].set_ylim(y.min(), y.max())
    if zoom is not None:
        zx, zy = panels[1][0], panels[1][1]
        axes[0].add_patch(
            plt.Rectangle(
                (zx.min(), zy.min()), np.ptp(zx), np.ptp(zy), fill=False, ec="white", lw=1.2
            )
        )
        axes[1].set_title(
            f"zoom: {len(zx)} x {len(zy)} initial states in the white box", fontsize=9
        )
    handles = [Patch(color=_colour(a.id - 1), label=_name(a)) for a in result.attractors]
    if result.unsettled:
        handles.append(Patch(color=_UNSETTLED, label=f"unsettled ({100 * result.unsettled:.1f}%)"))
    if result.diverged:
        handles.append(Patch(color=_DIVERGED, label=f"diverged ({100 * result.diverged:.1f}%)"))
    axes[-1].legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fixed = ", ".join(f"{n}={float(getattr(result.model, n)):g}" for n in _parameters(result))
    axes[0].set_title(
        f"basins, attractors found ({fixed}; {len(x)} x {len(y)} initial states)", fontsize=9
    )
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_attractor_samples(result, path: str) -> None:
    """Random or explicit initial states of `result` (an `Attractors`) in the plane of
    the state's first two components, coloured by the attractor each reached, with the
    attractors' section points on top."""
    from matplotlib.lines import Line2D

    plt = pyplot()
    states = np.asarray(result.initial_states)
    labels = np.asarray(result.labels).reshape(-1)
    fig, ax = plt.subplots(figsize=(8.0, 5.2), dpi=120)
    colour = [
        _colour(label - 1) if label > 0 else (_UNSETTLED if label == 0 else _DIVERGED)
        for label in labels
    ]
    ax.scatter(states[:, 0], states[:, 1], c=colour, s=4, lw=0, rasterized=True)
    for a in result.attractors:
        ax.plot(a.points[:, 0], a.points[:, 1], "o", ms=3.5, mfc="white", mec="black", mew=0.7)
    handles = [
        Line2D([], [], marker="o", ls="none", color=_colour(a.id - 1), label=_name(a))
        for a in result.attractors
    ]
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    names = result.state_names
    ax.set_xlabel(AXIS_LABELS.get(f"{names[0]}0", f"{names[0]}0"))
    ax.set_ylabel(AXIS_LABELS.get(f"{names[1]}0", f"{names[1]}0"))
    ax.set_title(f"{labels.size} initial states, coloured by the attractor reached", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _parameters(result):
    from ..models._base import parameter_names

    return parameter_names(result.model)


def plot_fractions(continuation, path: str, *, component: int | None = None) -> None:
    """Over a 1-D continuation: the basin fractions stacked (each attractor's colour by
    its global id, then unsettled and diverged), and under them each attractor's
    section points over the parameter (`component`: which state component, default
    the first that is not an angle), and its lambda_1 where computed."""
    if len(continuation.shape) != 1:
        raise InputError(
            f"plot_fractions needs a continuation over one parameter, got "
            f"{len(continuation.shape)}: {', '.join(continuation.parameters)}"
        )
    plt = pyplot()
    ((name, values),) = continuation.parameters.items()
    ids = continuation.attractor_ids
    fractions = continuation.fractions
    lam = continuation.lambda_1
    has_lambda = bool(np.isfinite(lam).any())
    names = continuation.state_names
    results = continuation.results
    angles = results[0].angles if results else ()
    if component is None:
        component = next((c for c in range(len(names)) if c not in angles), 0)
    rows = 3 if has_lambda else 2
    fig, axes = plt.subplots(
        rows, 1, figsize=(8.4, 2.6 * rows + 0.8), dpi=120, sharex=True, squeeze=False
    )
    axes = list(axes[:, 0])
    stack = [fractions[:, k] for k in range(len(ids))] + [
        continuation.unsettled,
        continuation.diverged,
    ]
    colours = [_colour(i - 1) for i in ids] + [_UNSETTLED, _DIVERGED]
    labels = [f"attractor {i} ({'/'.join(sorted(continuation.kinds[i]))})" for i in ids] + [
        "unsettled",
        "diverged",
    ]
    axes[0].stackplot(values, *stack, colors=colours, labels=labels, step=None, lw=0)
    axes[0].set_ylim(0, 1)
    axes[0].set_ylabel("basin fraction")
    axes[0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    for event in continuation.events:
        if event["kind"] in ("birth", "death", "merge", "split"):
            axes[0].axvline(event[name], color="black", lw=0.4, ls=":")
    for flat, (result, row) in enumerate(zip(results, continuation.ids)):
        for attractor, i in zip(result.attractors, row):
            p = attractor.points[:, component]
            axes[1].plot(
                np.full(p.shape, values[flat]),
                p,
                ".",
                ms=1.6,
                color=_colour(i - 1),
                rasterized=True,
            )
    state = names[component]
    axes[1].set_ylabel(f"section points, {state}")
    if has_lambda:
        for k, i in enumerate(ids):
            axes[2].plot(values, lam[:, k], "o-", ms=2.5, lw=0.8, color=_colour(i - 1))
        axes[2].axhline(0, color="black", lw=0.5)
        axes[2].set_ylabel(r"$\lambda_1$ (1/s)")
    axes[-1].set_xlabel(AXIS_LABELS.get(name, name))
    axes[0].set_title(
        f"basin fractions of {results[0].labels.size} initial states at each of "
        f"{len(values)} values, attractors matched (threshold {continuation.threshold:g})",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
