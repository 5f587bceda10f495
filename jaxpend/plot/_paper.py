"""The paper's figures, redrawn from `jaxpend._paper.results.PaperResults`.

Every function takes the results and an output directory, writes one PNG and returns its
file name. `PAPER_FIGURES` lists them in the paper's order; `jaxpend paper` draws them
all. Axes carry units; wrapped angles are drawn with the line broken where theta jumps
across +-pi, so no spurious horizontal lines cross the plot.
"""

import os

import numpy as np

from ._common import pyplot

__all__ = ["PAPER_FIGURES", "break_at_wraps", "lyapunov_convergence", "reproduce_paper"]

_DPI = 120


def break_at_wraps(theta, v, *, jump=np.pi):
    """(theta, v) with NaN inserted wherever theta jumps by more than `jump` (a wrap).

    matplotlib leaves a gap at a NaN, so the curve of a wrapped angle is drawn without
    the line segment across the whole [-pi, pi) window at each wrap.
    """
    theta = np.asarray(theta, dtype=float)
    v = np.asarray(v, dtype=float)
    cuts = np.nonzero(np.abs(np.diff(theta)) > jump)[0] + 1
    return np.insert(theta, cuts, np.nan), np.insert(v, cuts, np.nan)


def _save(fig, directory, name):
    path = os.path.join(directory, name)
    # Write beside the target and rename: an interrupted run leaves no half-written PNG.
    temporary = os.path.join(directory, f".tmp-{name}")
    fig.savefig(temporary, format="png")
    os.replace(temporary, path)
    pyplot().close(fig)
    return name


def _label(value):
    return f"{value:g}"


# The oscillator's quantities, each labelled the same on every figure that draws it.
_OSCILLATOR_AXES = {"ts": "time t (s)", "x": "position x (m)", "v": "velocity v (m/s)"}


def _oscillator_curve(directory, name, osc, x, y, title, *, figsize):
    """The oscillator's quantity `y` against `x` (names in `_OSCILLATOR_AXES`), written
    as `name`."""
    fig, ax = pyplot().subplots(figsize=figsize, dpi=_DPI, layout="constrained")
    ax.plot(getattr(osc, x), getattr(osc, y), lw=1.2)
    ax.set_xlabel(_OSCILLATOR_AXES[x])
    ax.set_ylabel(_OSCILLATOR_AXES[y])
    ax.set_title(title)
    ax.grid(alpha=0.3)
    return _save(fig, directory, name)


def oscillator_position(results, directory):
    """Paper fig. 2: x(t) of the spring oscillator."""
    osc = results.oscillator
    title = f"Spring oscillator, k = {_label(osc.k)} N/m, m = {_label(osc.m)} kg (paper fig. 2)"
    return _oscillator_curve(
        directory, "oscillator_position.png", osc, "ts", "x", title, figsize=(7, 4)
    )


def oscillator_phase(results, directory):
    """Paper fig. 3: the oscillator's phase portrait, an ellipse, with its period."""
    osc = results.oscillator
    title = (
        f"Oscillator phase portrait (paper fig. 3)\n"
        f"measured period T = {osc.period:.4f} s (2 pi / 3 = {2 * np.pi / 3:.4f} s)"
    )
    return _oscillator_curve(
        directory, "oscillator_phase.png", osc, "x", "v", title, figsize=(5.5, 5)
    )


def pendulum_angle(results, directory):
    """Paper fig. 5: theta(t) at A = 1, settling to a periodic oscillation by ~100 s."""
    plt = pyplot()
    first = results.first
    fig, ax = plt.subplots(figsize=(7, 4), dpi=_DPI, layout="constrained")
    ax.plot(first.ts, first.theta, lw=1.0)
    ax.axvline(
        results.first_settled,
        color="0.4",
        ls="--",
        lw=1,
        label=f"t = {results.first_settled:g} s: transient over",
    )
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(r"angle $\theta$ (rad)")
    ax.set_title(f"Damped driven pendulum, A = {_label(first.A)} rad/s$^2$ (paper fig. 5)")
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    return _save(fig, directory, "pendulum_angle_A1.png")


def pendulum_phase(results, directory):
    """Paper fig. 6: the A = 1 phase portrait after the transient, theta wrapped."""
    plt = pyplot()
    first = results.first
    keep = first.ts > results.first_settled
    theta, v = break_at_wraps(_wrap(first.theta[keep]), first.v[keep])
    fig, ax = plt.subplots(figsize=(6, 5), dpi=_DPI, layout="constrained")
    ax.plot(theta, v, lw=1.2)
    _angle_axis(ax)
    ax.set_title(
        f"Phase portrait, A = {_label(first.A)} rad/s$^2$, "
        f"t > {results.first_settled:g} s (paper fig. 6)"
    )
    return _save(fig, directory, "pendulum_phase_A1.png")


def _wrap(theta):
    return np.mod(np.asarray(theta) + np.pi, 2 * np.pi) - np.pi


def _angle_axis(ax):
    ax.set_xlim(-np.pi, np.pi)
    ax.set_xticks(
        np.pi * np.array([-1, -0.5, 0, 0.5, 1]), [r"$-\pi$", r"$-\pi/2$", "0", r"$\pi/2$", r"$\pi$"]
    )
    ax.set_xlabel(r"angle $\theta$ (rad, wrapped to $[-\pi, \pi)$)")
    ax.set_ylabel(r"angular velocity $\dot\theta$ (rad/s)")
    ax.grid(alpha=0.3)


_PAPER_FIG = {1.35: 7, 1.45: 8, 1.47: 9, 1.5: 10}


def _portrait(ax, results, index, *, small=False):
    portraits = results.portraits
    A = float(portraits.A[index])
    theta, v = break_at_wraps(_wrap(portraits.theta[index]), portraits.v[index])
    ax.plot(
        theta,
        v,
        lw=0.6 if A >= 1.5 else 1.0,
        color="C0",
        label=f"t in [{portraits.ts[0]:.0f}, {portraits.ts[-1]:.0f}] s",
    )
    # Stroboscopic points inside the plotted window: p distinct points for period p.
    section = results.section
    in_window = section.ts <= portraits.ts[-1]
    ax.plot(
        section.theta[index, in_window],
        section.v[index, in_window],
        "o",
        ms=4 if small else 5,
        mfc="C3",
        mec="k",
        mew=0.5,
        label="once per drive period",
        zorder=3,
    )
    _angle_axis(ax)
    period = int(results.periods[index])
    kind = f"period {period}" if period else "no period <= 64: chaotic"
    figure = _PAPER_FIG.get(round(A, 2))
    suffix = f" (paper fig. {figure})" if figure and not small else ""
    ax.set_title(f"A = {_label(A)} rad/s$^2$: {kind}{suffix}", fontsize=10 if small else None)
    return A


def phase_portrait_figure(index):
    """Paper figs. 7-10: the phase portrait at the `index`-th amplitude, after transient."""

    def figure(results, directory):
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(6, 5), dpi=_DPI, layout="constrained")
        A = _portrait(ax, results, index)
        ax.legend(loc="upper right", fontsize=8)
        return _save(fig, directory, f"phase_A{_label(A)}.png")

    figure.__name__ = f"phase_portrait_{index}"
    return figure


def transition_to_chaos(results, directory):
    """Figs. 7-10 side by side: period 1, 2, 4, then the strange attractor."""
    plt = pyplot()
    indices = [i for i, a in enumerate(results.portraits.A) if round(float(a), 2) in _PAPER_FIG]
    fig, axes = plt.subplots(2, 2, figsize=(10, 8), dpi=_DPI, layout="constrained", sharex=True)
    for ax, index in zip(axes.flat, indices):
        _portrait(ax, results, index, small=True)
    for ax in axes[0]:  # the x axis is shared: label it once, under the bottom row
        ax.set_xlabel("")
    fig.suptitle(
        r"Period doubling to chaos, $\omega$ = 2/3 rad/s "
        f"(after a {results.transient_time:.0f} s transient)"
    )
    return _save(fig, directory, "transition_to_chaos.png")


def lyapunov_separation(results, directory):
    """Paper fig. 11: |dtheta|(t) of two trajectories eps apart, with the fitted line."""
    plt = pyplot()
    lyap = results.lyapunov
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=_DPI, layout="constrained")
    positive = lyap.separation > 0
    ax.semilogy(
        lyap.ts[positive], lyap.separation[positive], lw=0.8, label=r"$|\theta_2 - \theta_1|$"
    )
    window = (lyap.ts >= lyap.fit_window[0]) & (lyap.ts <= lyap.fit_window[1])
    line = np.exp(lyap.intercept + lyap.slope * lyap.ts[window])
    ax.semilogy(
        lyap.ts[window],
        line,
        color="C3",
        lw=1.8,
        label=rf"fit: $\lambda$ = {lyap.slope:.4f} 1/s (paper: 0.0613)",
    )
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(r"separation $|\Delta\theta|$ (rad)")
    ax.set_title(
        rf"Two trajectories $\epsilon$ = {lyap.eps:.3e} rad apart, "
        f"A = {_label(lyap.A)} rad/s$^2$ (paper fig. 11)"
    )
    ax.legend(loc="upper left")
    ax.grid(alpha=0.3, which="both")
    return _save(fig, directory, "lyapunov_separation.png")


def poincare_section(results, directory):
    """The paper's future work: the stroboscopic (Poincare) section of the attractor."""
    plt = pyplot()
    section = results.section
    index = int(np.argmax(section.A))
    fig, ax = plt.subplots(figsize=(7, 5.5), dpi=_DPI, layout="constrained")
    ax.plot(section.theta[index], section.v[index], ".", ms=1.5, color="k", alpha=0.6, mew=0)
    _angle_axis(ax)
    ax.set_title(
        f"Poincare (stroboscopic) section, A = {_label(float(section.A[index]))} "
        f"rad/s$^2$: the strange attractor\n{section.theta.shape[-1]} points at "
        f"t = kT, T = 2 pi / omega, after a {results.transient_time:.0f} s transient"
    )
    return _save(fig, directory, f"poincare_A{_label(float(section.A[index]))}.png")


def _portrait_figures():
    # One figure per amplitude of the paper's figs. 7-10 (indices into the batch, A = 1
    # has its own figures above).
    return tuple(phase_portrait_figure(i) for i in range(1, 5))


# In the paper's order. To add a figure, append `def f(results, directory) -> file name`.
PAPER_FIGURES = (
    oscillator_position,
    oscillator_phase,
    pendulum_angle,
    pendulum_phase,
    *_portrait_figures(),
    transition_to_chaos,
    lyapunov_separation,
    poincare_section,
)


def lyapunov_convergence(results, comparison, directory):
    """`lyapunov_convergence.png`: the paper's pair with its regression line beside the
    running tangent estimate and the renormalised pair's (`TangentComparison`)."""
    from ._lyapunov import plot_convergence

    lyap = results.lyapunov
    name = "lyapunov_convergence.png"
    plot_convergence(
        os.path.join(directory, name),
        comparison.history,
        comparison.drive_period,
        transient=comparison.transient,
        two_trajectory=comparison.pair_history,
        paper_fit={
            "t": lyap.ts,
            "separation": lyap.separation,
            "slope": lyap.slope,
            "intercept": lyap.intercept,
        },
    )
    return name


def reproduce_paper(directory: str, **options) -> dict:
    """Compute the paper (`jaxpend._paper.results.compute_paper(**options)`), draw every
    figure into `directory` as PNG (the paper's, then the tangent-space convergence),
    and write `summary.json` there.

    **Returns:** the summary dict (as written to `directory/summary.json`).
    """
    from .._core.files import write_text_atomic
    from .._paper.results import compute_paper, summary, summary_json, tangent_comparison

    results = compute_paper(**options)
    os.makedirs(directory, exist_ok=True)
    figures = [draw(results, directory) for draw in PAPER_FIGURES]
    comparison = tangent_comparison(results)
    figures.append(lyapunov_convergence(results, comparison, directory))
    result = {**summary(results, figures), **comparison.items}
    write_text_atomic(os.path.join(directory, "summary.json"), summary_json(result))
    return result
