"""The paper reproduced: every computation behind its figures (drawn by `jaxpend.plot`).

The paper (docs/paper.md) integrates, with scipy's `odeint`:

- the spring oscillator, k = 9 N/m, m = 1 kg, x0 = 5 m, v0 = 0, t in [0, 10] s with
  N = 1000 points (its figs. 2, 3), whose period is 2 pi / sqrt(k/m) = 2.094 s;
- the pendulum of equation (4) at A = 1, t in [0, 200] s, N = 20000 (figs. 5, 6);
- the pendulum at A = 1.35, 1.45, 1.47, 1.5 with omega = 2/3 (figs. 7-10): period 1,
  2, 4 and chaos;
- the two-trajectory Lyapunov estimate at A = 1.5 (fig. 11, lambda = 0.0613 1/s);

and names the Poincare section as future work. Here each of these is one batched call:
one `simulate` for all five amplitudes, one `stroboscope` for the sections and the
periods, one `paper_lyapunov` pair, one oscillator solve.

Transient: the period-4 orbit at A = 1.47 repeats to 1e-6 (the period detector's
tolerance) only after 67 drive periods and to 1e-9 after 99 (measured from theta0 =
0.5, v0 = 0; period 2 at A = 1.45 needs 31 and 49), so portraits and sections start
after `transient = 100` drive periods (942 s at omega = 2/3).

Beyond the paper, `tangent_comparison` computes the tangent-space spectrum at the
paper's chaotic case beside the paper's pair (`jaxpend paper` draws it as
`lyapunov_convergence.png`). Drawing is the plot layer's (`jaxpend.plot._paper`): this
module computes and summarises only.
"""

import dataclasses
import json
import math

import diffrax
import jax.numpy as jnp
import numpy as np

from .._analysis.paper_lyapunov import PAPER_EPS, paper_lyapunov
from .._analysis.periods import detect_period, rotation_number
from .._analysis.section import stroboscope
from .._analysis.tangent_lyapunov import tangent_lyapunov
from .._analysis.two_trajectory import two_trajectory_lyapunov
from .._core.errors import InputError
from .._core.json_values import to_builtin
from .._core.precision import resolve_dtype
from .._integration.simulate import simulate
from ..models import DampedDrivenPendulum, SpringOscillator

__all__ = [
    "PaperResults",
    "compute_paper",
    "measured_period",
    "summary",
    "TangentComparison",
    "tangent_comparison",
    "summary_json",
    "PAPER_AMPLITUDES",
]

# A = 1 (figs. 5, 6), then the period-doubling amplitudes of figs. 7-10, in rad/s^2.
PAPER_AMPLITUDES = (1.0, 1.35, 1.45, 1.47, 1.5)
# The paper's reported Lyapunov exponent (section 3), for comparison only.
PAPER_REPORTED_LYAPUNOV = 0.06132158503950399
# The default method's tableau (Dopri8) as diffrax ships it: inside `diffeqsolve` it
# compiles in less than half the time of `DEFAULT_SOLVER`'s unrolled step (3.1 against
# 7.4 s for the five-amplitude solve, measured on this 2-core CPU), and compile time is
# most of this command's run time; the stroboscope keeps the default.
_SOLVER = diffrax.Dopri8()


@dataclasses.dataclass(frozen=True)
class _Oscillator:
    k: float
    m: float
    ts: np.ndarray
    x: np.ndarray
    v: np.ndarray
    period: float


@dataclasses.dataclass(frozen=True)
class _Trajectory:
    A: float
    ts: np.ndarray
    theta: np.ndarray
    v: np.ndarray


@dataclasses.dataclass(frozen=True)
class _Portraits:
    A: np.ndarray  # (n_amplitudes,)
    ts: np.ndarray  # (n,) after the transient
    theta: np.ndarray  # (n_amplitudes, n), unwrapped
    v: np.ndarray


@dataclasses.dataclass(frozen=True)
class _Section:
    A: np.ndarray
    ts: np.ndarray  # (samples,) times t = k T of the samples
    theta: np.ndarray  # (n_amplitudes, samples), wrapped to [-pi, pi)
    v: np.ndarray


@dataclasses.dataclass(frozen=True)
class _Lyapunov:
    A: float
    ts: np.ndarray
    separation: np.ndarray
    slope: float
    intercept: float
    fit_window: tuple
    eps: float
    merged: bool
    fit_samples: int


@dataclasses.dataclass(frozen=True)
class PaperResults:
    """Everything the paper's figures show, as NumPy arrays (see `compute_paper`)."""

    oscillator: _Oscillator
    first: _Trajectory  # A = 1 over [0, 200] s
    first_settled: float  # s; the paper's "after 100 s" for the A = 1 phase portrait
    portraits: _Portraits
    section: _Section
    periods: np.ndarray  # (n_amplitudes,) detected period, 0 = none
    rotation: np.ndarray  # (n_amplitudes,) net turns per cycle
    lyapunov: _Lyapunov
    transient: int  # drive periods
    transient_time: float  # s
    parameters: dict
    precision: str


def measured_period(ts, x) -> float:
    """The period of an oscillation from its zero crossings, in the units of `ts`.

    Crossing times are found by linear interpolation between the samples either side of
    each sign change; near a zero of a sinusoid the curvature vanishes, so the error of
    the interpolation is third order in the sample spacing. Consecutive crossings are
    half a period apart: the period is twice the least-squares slope of crossing time
    against crossing number.

    **Raises:** `ValueError` if fewer than 3 crossings are found.
    """
    ts = np.asarray(ts, dtype=float)
    x = np.asarray(x, dtype=float)
    i = np.nonzero(np.signbit(x[1:]) != np.signbit(x[:-1]))[0]
    if i.size < 3:
        raise InputError(f"need at least 3 zero crossings to measure a period, found {i.size}")
    crossings = ts[i] - x[i] * (ts[i + 1] - ts[i]) / (x[i + 1] - x[i])
    return 2.0 * float(np.polyfit(np.arange(i.size), crossings, 1)[0])


def compute_paper(
    *,
    transient: int = 100,
    samples: int = 5000,
    g: float = 10.0,
    L: float = 10.0,
    beta: float = 0.5,
    omega: float = 2.0 / 3.0,
    theta0: float = 0.5,
    v0: float = 0.0,
    precision: str = "float64",
) -> PaperResults:
    """Run every computation of the paper's figures.

    **Arguments** (keyword-only; defaults are the paper's):

    - `transient`: drive periods discarded before the portraits and sections (100).
    - `samples`: stroboscopic samples per amplitude (5000); the A = 1.5 Poincare
      section has this many points, and the periods are detected over all of them.
    - `g`, `L`, `beta`, `omega`, `theta0`, `v0`: the pendulum's parameters and initial
      state (10, 10, 0.5, 2/3, 0.5, 0). The amplitudes are the paper's
      `PAPER_AMPLITUDES`; the oscillator is the paper's (k = 9, m = 1, x0 = 5, v0 = 0).
    - `precision`: "float64" (default) or "float32". In float32 the Lyapunov pair is
      started float32's machine epsilon apart instead of float64's, as the paper's
      "a value very close to the machine epsilon" prescribes.

    **Returns:** `PaperResults`.

    **Raises:** `ValueError` for a transient < 1, samples < 128 (the period detector
    tries periods up to 64 and needs two full cycles), or bad parameters.
    """
    dtype = resolve_dtype(precision)
    if int(transient) != transient or transient < 1:
        raise InputError(f"transient must be an integer >= 1 (drive periods), got {transient!r}")
    if int(samples) != samples or samples < 128:
        raise InputError(f"samples must be an integer >= 128, got {samples!r}")
    parameters = {"g": g, "L": L, "beta": beta, "omega": omega, "theta0": theta0, "v0": v0}

    # Section 1: the spring oscillator, t in [0, 10] s, N = 1000.
    k, m = 9.0, 1.0
    osc = simulate(
        SpringOscillator(k, m),
        (5.0, 0.0),
        0.0,
        10.0,
        n_save=1000,
        solver=_SOLVER,
        precision=precision,
    )
    osc_ys = np.asarray(osc.ys)
    osc_ts = np.asarray(osc.ts)
    oscillator = _Oscillator(
        k=k,
        m=m,
        ts=osc_ts,
        x=osc_ys[:, 0],
        v=osc_ys[:, 1],
        period=measured_period(osc_ts, osc_ys[:, 0]),
    )

    # Section 2: all amplitudes in one batch; saved over [0, 200] s for figs. 5, 6 and
    # over 200 s after the transient for figs. 7-10.
    amplitudes = jnp.asarray(PAPER_AMPLITUDES, dtype)
    model = DampedDrivenPendulum(g=g, L=L, beta=beta, A=amplitudes, omega=omega)
    drive_period = 2 * math.pi / omega
    transient_time = transient * drive_period
    n_paper = 20000
    ts = np.concatenate(
        [
            np.linspace(0.0, 200.0, n_paper),
            np.linspace(transient_time, transient_time + 200.0, n_paper),
        ]
    )
    t1 = max(200.0, transient_time + 200.0)
    sol = simulate(model, (theta0, v0), 0.0, t1, ts=ts, solver=_SOLVER, precision=precision)
    ys = np.asarray(sol.ys)
    first = _Trajectory(
        A=PAPER_AMPLITUDES[0], ts=ts[:n_paper], theta=ys[0, :n_paper, 0], v=ys[0, :n_paper, 1]
    )
    portraits = _Portraits(
        A=np.asarray(PAPER_AMPLITUDES),
        ts=ts[n_paper:],
        theta=ys[:, n_paper:, 0],
        v=ys[:, n_paper:, 1],
    )

    # The future work: stroboscopic sections, and the periods detected on them.
    section = stroboscope(
        model, (theta0, v0), transient=transient, samples=samples, precision=precision
    )
    periods = detect_period(section.theta, section.v)
    rotation = rotation_number(section.turns, periods)
    section_ts = (transient + np.arange(samples)) * drive_period

    # Section 3: the paper's two-trajectory Lyapunov estimate at A = 1.5.
    eps = PAPER_EPS if precision == "float64" else float(jnp.finfo(dtype).eps)
    lyap_A = PAPER_AMPLITUDES[-1]
    lyap = paper_lyapunov(
        DampedDrivenPendulum(g=g, L=L, beta=beta, A=lyap_A, omega=omega),
        (theta0, v0),
        eps=eps,
        t1=200.0,
        n_save=n_paper,
        precision=precision,
    )
    lyapunov = _Lyapunov(
        A=lyap_A,
        ts=np.asarray(lyap.ts),
        separation=np.asarray(lyap.separation),
        slope=float(lyap.slope),
        intercept=float(lyap.intercept),
        fit_window=lyap.fit_window,
        eps=eps,
        merged=bool(lyap.merged),
        fit_samples=int(lyap.fit_samples),
    )

    return PaperResults(
        oscillator=oscillator,
        first=first,
        first_settled=100.0,
        portraits=portraits,
        section=_Section(
            A=np.asarray(PAPER_AMPLITUDES),
            ts=section_ts,
            theta=np.asarray(section.theta),
            v=np.asarray(section.v),
        ),
        periods=np.asarray(periods),
        rotation=np.asarray(rotation),
        lyapunov=lyapunov,
        transient=int(transient),
        transient_time=transient_time,
        parameters=parameters,
        precision=precision,
    )


def summary(results: PaperResults, figures: list[str]) -> dict:
    """The machine-readable summary written to `summary.json`."""
    lyap = results.lyapunov
    key = [f"{a:g}" for a in results.section.A]
    return {
        "oscillator_period": results.oscillator.period,
        "oscillator_period_formula": 2
        * math.pi
        / math.sqrt(results.oscillator.k / results.oscillator.m),
        # null when the method failed (the pair merged, see `_lyapunov_paper.py`).
        "paper_lyapunov": lyap.slope if math.isfinite(lyap.slope) else None,
        "paper_lyapunov_detail": {
            "A": lyap.A,
            "eps": lyap.eps,
            "fit_window": list(lyap.fit_window),
            "intercept": lyap.intercept,
            "fit_samples": lyap.fit_samples,
            "merged": lyap.merged,
            "final_separation": float(lyap.separation[-1]),
            "paper_reported": PAPER_REPORTED_LYAPUNOV,
        },
        "periods": {k: int(p) for k, p in zip(key, results.periods)},
        "rotation_numbers": {k: int(r) for k, r in zip(key, results.rotation)},
        "transient_periods": results.transient,
        "transient_time": results.transient_time,
        "section_samples": int(results.section.theta.shape[-1]),
        "parameters": results.parameters,
        "precision": results.precision,
        "figures": list(figures),
    }


@dataclasses.dataclass(frozen=True)
class TangentComparison:
    """The tangent-space spectrum at the paper's chaotic case, beside the paper's pair.

    - `history` (periods, 2): the running tangent estimate; `pair_history` (periods,):
      the renormalised pair's; `drive_period`, `transient`, `periods`: their times.
    - `items`: the summary's entries: `tangent_lyapunov` (lambda_1, 1/s),
      `tangent_spectrum`, `tangent_spectrum_sum` (= -beta to ~1e-11),
      `two_trajectory_lyapunov` and `tangent_lyapunov_detail`.
    """

    history: np.ndarray
    pair_history: np.ndarray
    drive_period: float
    transient: int
    periods: int
    items: dict


def tangent_comparison(results: PaperResults, *, periods=2000, transient=200):
    """The tangent-space spectrum and the renormalised pair at the amplitude of
    `results.lyapunov` (the paper's other parameters and initial state)."""
    p = results.parameters
    lyap = results.lyapunov
    model = DampedDrivenPendulum(g=p["g"], L=p["L"], beta=p["beta"], A=lyap.A, omega=p["omega"])
    y0 = (p["theta0"], p["v0"])
    spectrum = tangent_lyapunov(
        model, y0, periods=periods, transient=transient, history=True, precision=results.precision
    )
    pair = two_trajectory_lyapunov(
        model, y0, periods=periods, transient=transient, history=True, precision=results.precision
    )
    exponents = np.asarray(spectrum.exponents, dtype=float)
    items = {
        "tangent_lyapunov": float(exponents[0]),
        "tangent_spectrum": exponents.tolist(),
        "tangent_spectrum_sum": float(exponents.sum()),
        "two_trajectory_lyapunov": float(pair.lambda_max),
        "tangent_lyapunov_detail": {
            "A": float(lyap.A),
            "periods": periods,
            "transient": transient,
            "method": "tangent space, Benettin et al. 1980",
        },
    }
    return TangentComparison(
        history=np.asarray(spectrum.history),
        pair_history=np.asarray(pair.history),
        drive_period=2 * np.pi / p["omega"],
        transient=transient,
        periods=periods,
        items=items,
    )


def summary_json(summary_dict: dict) -> str:
    """`summary.json`'s text."""
    return json.dumps(summary_dict, indent=2, default=to_builtin) + "\n"
