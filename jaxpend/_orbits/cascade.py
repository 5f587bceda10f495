"""Period-doubling cascades: doublings located level after level, and doubling curves.

`cascade` starts from the attractor at `start`, continues its orbit (period p) until a
multiplier reaches -1, locates that doubling on the augmented system, switches to the
period-2p branch along the multiplier's eigenvector, and repeats. Branch switching: at
the doubling point (y*, lambda*) the fixed point of P^2p has a pitchfork, the new branch
leaving along v, the eigenvector of D P^p for -1. One arclength corrector step of the
period-2p problem with tangent (v, 0) from (y* + h v, lambda*) lands on the new branch
(a distance O(h^2) away) rather than on the old one (O(h) away); it is accepted only if
its orbit does not repeat after p periods.

The doubling points lambda_n accumulate geometrically at the onset of chaos, and the
ratios delta_n = (lambda_n - lambda_(n-1)) / (lambda_(n+1) - lambda_n) tend to
Feigenbaum's delta = 4.669201609... (Feigenbaum 1978), for the driven pendulum as for
the logistic map.

Over a grid of a second parameter the doublings are followed in batched solves by
`doubling_curves.py`.
"""

import dataclasses
import math

import numpy as np

from .._core.errors import ConvergenceError, InputError
from .._core.labelled import attach, to_dataset
from .._integration.stepping import DEFAULT_SOLVER, DEFAULT_STEPS_PER_PERIOD
from ..models._base import state_names_of
from .branch import BifurcationEvent, Branch
from .continuation import check_parameter, continue_orbit, make_branch, march
from .corrector import _e_last, _Setup, _solve
from .labels import cascade_labels, provenance
from .shooting import (
    _check_scalar_model,
    _transient,
    angle_mask,
    orbit_points,
    require_float64,
    with_parameter,
)

__all__ = [
    "Cascade",
    "cascade",
    "extended_branches",
    "feigenbaum_ratios",
    "attractor_orbit",
    "FEIGENBAUM_DELTA",
]


FEIGENBAUM_DELTA = 4.669201609102990


@dataclasses.dataclass(frozen=True)
class Cascade:
    """The doublings of a cascade.

    - `parameter`: the continued parameter.
    - `points`: the located doublings, in order (`period` is the orbit's period before
      it doubles, `value` the parameter value).
    - `delta`: delta_n = (p_n - p_(n-1)) / (p_(n+1) - p_n), n = 2..len(points) - 1.
    - `feigenbaum`: Feigenbaum's delta, for comparison.
    - `branches`: the continued branches, one per level (for plots).
    - `complete`: all `levels` doublings were located; else `message` says what
      stopped the cascade, and where.
    """

    parameter: str
    points: tuple[BifurcationEvent, ...]
    delta: np.ndarray
    branches: tuple[Branch, ...]
    complete: bool
    message: str
    feigenbaum: float = FEIGENBAUM_DELTA
    provenance: dict = dataclasses.field(default_factory=dict)

    @property
    def reason(self) -> str:
        """Why the cascade stopped early ("" when it is complete)."""
        return "" if self.complete else self.message

    def to_xarray(self):
        """The cascade as an `xarray.Dataset`: the doublings along `doubling` (period,
        parameter value, state, multipliers), the ratios along `ratio`, Feigenbaum's
        delta, completeness and settings as attributes.

        **Raises:** `MissingExtraError` without the extra `jaxpend[xarray]`.
        """
        return to_dataset(self.arrays())

    def arrays(self) -> dict:
        """Everything as numpy arrays, for `np.savez` (one row per located doubling),
        with the Dataset's description."""
        k = len(self.points)
        n = len(self.points[0].state) if k else len(self.provenance.get("state_names", ()))
        return attach(
            {
                "parameter": np.array(self.parameter),
                "period": np.array([e.period for e in self.points], np.int32),
                "value": np.array([e.value for e in self.points], float),
                "state": np.array([e.state for e in self.points], float).reshape(k, n),
                "multipliers": np.array([e.multipliers for e in self.points], complex).reshape(
                    k, n
                ),
                "delta": self.delta,
                "feigenbaum": np.array(self.feigenbaum),
                "complete": np.array(self.complete),
                "message": np.array(self.message),
                "reason": np.array(self.reason),
            },
            cascade_labels(self),
        )

    def to_json(self) -> dict:
        return {
            "parameter": self.parameter,
            "points": [
                {
                    "period": int(e.period),
                    "value": float(e.value),
                    "multipliers": [[float(m.real), float(m.imag)] for m in e.multipliers],
                }
                for e in self.points
            ],
            "delta": [float(d) for d in self.delta],
            "feigenbaum": self.feigenbaum,
            "complete": bool(self.complete),
            "message": self.message,
            "reason": self.reason,
        }


def feigenbaum_ratios(values) -> np.ndarray:
    """delta_n = (p_n - p_(n-1)) / (p_(n+1) - p_n) for consecutive doubling points."""
    p = np.asarray(values, float)
    if len(p) < 3:
        return np.zeros(0)
    gaps = np.diff(p)
    return gaps[:-1] / gaps[1:]


def attractor_orbit(model, y0, transient, solver, steps, t0, *, max_period=64, same_tol=1e-7):
    """The attractor reached from y0 after `transient` periods, if periodic.

    **Returns:** (state, period) or (state, None) when no period <= max_period repeats
    to `same_tol`.
    """
    mask = angle_mask(model)
    y = _transient(model, np.asarray(y0, float)[None], transient, solver, steps, t0)[0]
    points = orbit_points(model, None, None, y[None], max_period + 1, solver, steps, t0)[0]
    delta = points[1:] - points[0]
    delta = np.where(mask, np.mod(delta + math.pi, 2 * math.pi) - math.pi, delta)
    repeats = np.flatnonzero(np.max(np.abs(delta), axis=1) < same_tol)
    return points[0], (int(repeats[0]) + 1 if repeats.size else None)


def _switch(setup, event, h):
    """A point on the period-2p branch next to a doubling, and its tangent, or None."""
    n = len(event.state)
    x_star = np.append(event.state, event.value)
    _, _, _, dg, _ = _solve(setup, x_star, _e_last(n), 0)
    m = dg[:, :n] + np.eye(n)
    if not np.all(np.isfinite(m)):
        return None  # the monodromy at the doubling is not resolved: no direction to take
    mu, vectors = np.linalg.eig(m)
    k = int(np.argmin(np.abs(mu + 1.0)))
    v = np.real(vectors[:, k])
    v = v / np.linalg.norm(v)
    doubled = dataclasses.replace(setup, periods=2 * setup.periods)
    tangent = np.append(v, 0.0)
    # The new branch curves away like lambda - lambda* ~ c h^2 with c growing level by
    # level (c ~ 5e3 for the period-32 orbit of the pendulum), so smaller offsets are
    # tried when h overshoots Newton's basin.
    for scale in (1.0, 0.1, 0.01, 0.001):
        x_new, ok, _, _, t_new = _solve(doubled, x_star + scale * h * tangent, tangent, 20)
        if not ok:
            continue
        # Not the old orbit: P^p(y) != y.
        _, still_p, _, _, _ = _solve(setup, x_new, _e_last(n), 0)
        if not still_p:
            return doubled, x_new, t_new
    return None


def cascade(
    model,
    parameter: str,
    start: float,
    stop: float,
    *,
    y0=None,
    transient: int = 500,
    levels: int = 8,
    h: float = 1e-4,
    tol: float = 1e-10,
    max_points: int = 400,
    t0: float = 0.0,
    solver=DEFAULT_SOLVER,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    precision: str = "float64",
) -> Cascade:
    """Locate the period doublings of a cascade from the attractor at `start`.

    **Arguments:**

    - `model`: a driven model with scalar parameters (its value of `parameter` is
      ignored: the cascade runs from `start` to `stop`).
    - `parameter`: the parameter, e.g. "A"; `start`, `stop`: its range.
    - `y0`: the initial state of the run to the attractor (default the model's
      `initial_state`, theta0 = 0.5, v0 = 0 for the pendulum).
    - `transient`: periods run to reach the attractor at `start` (default 500).
    - `levels`: how many doublings to locate at most (default 8).
    - `h`: the offset along the -1 eigenvector for branch switching (default 1e-4).
    - `tol`, `max_points` (per level), `t0`, `solver`, `steps_per_period`: as for
      `continue_orbit`.
    - `precision`: "float64" only.

    **Returns:** a `Cascade`. It stops early, with `complete=False` and a message, when
    no doubling lies before `stop`, a branch cannot be continued or switched, or a
    doubling is no longer separated from the previous one by more than 1e3 times its
    location error (float64 no longer resolves the level).

    **Raises:** `ValueError` for bad arguments or float32.
    """
    require_float64(precision, "cascade")
    model = _check_scalar_model(model, "cascade")
    check_parameter(model, parameter)
    names = state_names_of(model)
    n = len(names)
    for name, value in (("start", start), ("stop", stop)):
        if not (isinstance(value, int | float) and math.isfinite(value)):
            raise InputError(f"{name} must be a finite number, got {value!r}")
    if start == stop:
        raise InputError(f"stop must differ from start, got start = stop = {start!r}")
    if int(levels) != levels or levels < 1:
        raise InputError(f"levels must be an integer >= 1, got {levels!r}")
    if int(transient) != transient or transient < 0:
        raise InputError(f"transient must be an integer >= 0, got {transient!r}")
    if not (h > 0 and math.isfinite(h)):
        raise InputError(f"h must be a finite number > 0, got {h!r}")
    y0 = np.asarray(getattr(model, "initial_state", ()) if y0 is None else y0, float)
    if y0.shape != (n,) or not np.all(np.isfinite(y0)):
        raise InputError(f"y0 must be a finite state of shape ({n},), got {y0.shape}")
    model = with_parameter(model, parameter, float(start))
    steps = int(steps_per_period)
    made = provenance(
        model, solver=solver, steps_per_period=steps, transient=int(transient), tol=tol, t0=t0
    )
    y, period = attractor_orbit(model, y0, int(transient), solver, steps, t0)
    where = f"{parameter}={start:g}"
    if period is None:
        return Cascade(
            parameter,
            (),
            np.zeros(0),
            (),
            False,
            f"the attractor at {where} is not periodic (no period <= 64 after "
            f"{transient} periods): start the cascade where the attractor is periodic",
            provenance=made,
        )
    setup = _Setup(model, parameter, period, tol, solver, steps, t0)
    x, ok, _, _, tangent = _solve(setup, np.append(y, start), _e_last(n), 30)
    if not ok:
        return Cascade(
            parameter,
            (),
            np.zeros(0),
            (),
            False,
            f"Newton's method did not converge on the period-{period} attractor at {where}",
            provenance=made,
        )
    if math.copysign(1.0, tangent[n]) != math.copysign(1.0, stop - start):
        tangent = -tangent
    span = abs(stop - start)
    points, branches = [], []
    message, complete = "", False
    ds, dlam_max, skip = span / 100, span / 20, ()
    for level in range(int(levels)):
        xs, _, mus, events, reached, branch_message = march(
            setup,
            x,
            tangent,
            stop,
            ds=ds,
            ds_min=1e-12,
            ds_max=max(ds, 0.05),
            max_points=int(max_points),
            halt_on=("doubling",),
            skip_first=skip,
            dlam_max=dlam_max,
        )
        branches.append(make_branch(setup, xs, mus, events, reached, branch_message))
        doublings = [e for e in events if e.kind == "doubling"]
        if not doublings:
            message = (
                f"no doubling of the period-{setup.periods} orbit before {parameter}={stop:g}: "
                f"{branch_message}"
            )
            break
        event = doublings[0]
        if not event.located:
            message = (
                f"the doubling of the period-{setup.periods} orbit near {parameter}="
                f"{event.value:.10g} was bracketed but Newton's method on the augmented "
                "system did not converge"
            )
            break
        if points:
            gap = abs(event.value - points[-1].value)
            if gap < 1e3 * max(event.error, 1e-16 * abs(event.value)):
                message = (
                    f"float64 no longer resolves level {level + 1}: the doubling at "
                    f"{parameter}={event.value:.15g} is {gap:.1e} from the previous one"
                )
                break
            dlam_max = gap / 8
        else:
            dlam_max = abs(event.value - start) / 8
        points.append(event)
        if level + 1 == levels:
            complete, message = True, f"located {levels} doublings"
            break
        switched = _switch(setup, event, h)
        if switched is None:
            message = (
                f"could not switch to the period-{2 * setup.periods} branch at the doubling "
                f"at {parameter}={event.value:.12g}"
            )
            break
        setup, x, tangent = switched
        ds, skip = h, ("fold",)
    return Cascade(
        parameter=parameter,
        points=tuple(points),
        delta=feigenbaum_ratios([e.value for e in points]),
        branches=tuple(branches),
        complete=complete,
        message=message,
        provenance=made,
    )


def extended_branches(model, result: Cascade, stop: float, *, max_points: int = 300, **options):
    """Each level's branch of a cascade continued from its start to `stop` (for plots:
    past its doubling the orbit goes on, unstable).

    `options` are passed to `continue_orbit` (e.g. `steps_per_period`). Returns the
    branches, complete or not (each says why in its `message`).
    """

    branches = []
    for branch in result.branches:
        start = with_parameter(model, result.parameter, float(branch.values[0]))
        try:
            branches.append(
                continue_orbit(
                    start,
                    branch.states[0],
                    result.parameter,
                    stop,
                    period=branch.period,
                    max_points=max_points,
                    **options,
                )
            )
        except ConvergenceError:  # the branch's first point no longer converges: keep it
            branches.append(branch)
    return branches
