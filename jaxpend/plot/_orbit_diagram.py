"""The orbit (bifurcation) diagram: stroboscopic theta against the swept parameter."""

import numpy as np

__all__ = ["plot_orbit_diagram", "AXIS_LABELS"]

AXIS_LABELS = {
    "A": r"drive amplitude $A$ (rad/s$^2$)",
    "omega": r"drive frequency $\omega$ (rad/s)",
    "beta": r"damping $\beta$ (1/s)",
    "g": r"gravity $g$ (m/s$^2$)",
    "L": r"length $L$ (m)",
    "theta0": r"initial angle $\theta_0$ (rad)",
    "v0": r"initial velocity $\dot\theta_0$ (rad/s)",
}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_orbit_diagram(result, path: str, *, title: str | None = None) -> None:
    """Draw `result` (an `OrbitSweep` with one axis and samples) to `path`.

    Top: every stroboscopic sample theta(kT) (wrapped to [-pi, pi)) against the swept
    parameter, one small point each, as orbit diagrams are drawn. Bottom: the detected
    period (0 = none: chaotic, quasi-periodic or unsettled), on a log2 scale.
    """
    if len(result.axes) != 1 or result.theta is None:
        raise ValueError(
            "plot_orbit_diagram needs a sweep over exactly one parameter with "
            f"its samples, got axes {list(result.axes)}"
        )
    plt = _pyplot()
    ((name, values),) = result.axes.items()
    theta = np.asarray(result.theta)
    x = np.broadcast_to(np.asarray(values)[:, None], theta.shape)
    fig, (ax, ax_p) = plt.subplots(
        2, 1, figsize=(8, 6), dpi=130, sharex=True, gridspec_kw={"height_ratios": [4, 1.3]}
    )
    ax.plot(x.ravel(), theta.ravel(), ",", color="k", alpha=0.6, rasterized=True)
    ax.set_ylim(-np.pi, np.pi)
    ax.set_yticks(
        [-np.pi, -np.pi / 2, 0, np.pi / 2, np.pi],
        [r"$-\pi$", r"$-\pi/2$", "0", r"$\pi/2$", r"$\pi$"],
    )
    ax.set_ylabel(r"$\theta(t_0 + kT)$ (rad, wrapped)")
    fixed = ", ".join(f"{k}={v:g}" for k, v in result.fixed.items() if k != name)
    ax.set_title(
        title
        or f"orbit diagram: {result.samples} samples after "
        f"{result.transient} drive periods\n({fixed})",
        fontsize=9,
    )
    period = np.asarray(result.period)
    shown = np.where(period > 0, period, 0.5)
    periodic = period > 0
    ax_p.plot(
        np.asarray(values)[periodic], shown[periodic], ".", ms=2, color="C0", label="periodic"
    )
    ax_p.plot(
        np.asarray(values)[~periodic],
        shown[~periodic],
        ".",
        ms=2,
        color="C3",
        label="none (chaotic / unsettled)",
    )
    ax_p.set_yscale("log", base=2)
    top = max(2, int(period.max()) if period.size else 2)
    ticks = [0.5] + [2**k for k in range(0, int(np.log2(top)) + 1)]
    ax_p.set_yticks(ticks, ["none"] + [str(t) for t in ticks[1:]])
    ax_p.set_ylim(0.35, top * 1.5)
    ax_p.set_ylabel("period\n(drive periods)")
    ax_p.set_xlabel(AXIS_LABELS.get(name, name))
    ax_p.legend(fontsize=7, loc="upper left", markerscale=3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
