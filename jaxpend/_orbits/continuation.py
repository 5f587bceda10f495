"""Pseudo-arclength continuation of periodic orbits in a parameter, and their bifurcations.

The unknowns are x = (y, lambda): the state of a period-p orbit at t0 and the value of
one model parameter. A branch is a curve of solutions of the n equations

    G(y, lambda) = P^p(y; lambda) - y - 2 pi w e_angles = 0

(`shooting.py`; the correctors are in `corrector.py`). Pseudo-arclength continuation
(Keller 1977) follows it with a step ds along the unit tangent t, the null vector of
DG: predictor x + ds t, then
Newton on G = 0 together with t . (x - x_pred) = 0, which stays solvable where the
branch turns back in lambda (a fold). All Jacobians come from forward-mode autodiff
through the fixed-step integrator.

Along the branch the monodromy matrix M = D_y G + I gives the Floquet multipliers and
three test functions, each vanishing at one codimension-one bifurcation of a map:

- period doubling, a real multiplier through -1: det(M + I);
- fold (saddle-node), a real multiplier through +1: det(M - I);
- Neimark-Sacker, a complex pair through the unit circle: det(M^[2] - I), with M^[2]
  the second compound matrix (2 x 2 minors of M), whose eigenvalues are the products
  mu_i mu_j; for n = 2 it is det(M) - 1. A sign change counts only where the pair
  nearest the circle is complex (otherwise it is a neutral saddle, no bifurcation).

An event bracketed by two branch points is located by Newton's method on the
augmented system G = 0, g = 0 in (y, lambda), g the test function (its derivative is
a second derivative of the flow, forward over forward): to about 1e-13 in lambda for
the discrete map, far inside the 1e-10 asked; the integrator's own error in the
located value is measured against the steps per period in docs/orbits.md.
"""

import math

import jax.numpy as jnp
import numpy as np

from .._core.errors import ConvergenceError, InputError
from .._integration.stepping import DEFAULT_SOLVER, DEFAULT_STEPS_PER_PERIOD
from ..models._base import parameter_names, state_names_of
from .branch import EVENT_KINDS, BifurcationEvent, Branch
from .corrector import _e_last, _locate, _Setup, _solve, second_compound
from .labels import provenance
from .search import PeriodicOrbit
from .shooting import _check_scalar_model, angle_mask, orbit_points, require_float64

__all__ = ["continue_orbit", "march", "make_branch", "check_parameter"]


def _sorted_eigvals(m):
    mu = np.linalg.eigvals(np.asarray(m))
    return mu[np.argsort(-np.abs(mu), kind="stable")]


def _eval_tests(m):
    m = np.asarray(m)
    n = m.shape[0]
    eye = np.eye(n)
    compound = np.asarray(second_compound(jnp.asarray(m)))
    ns = np.linalg.det(compound - np.eye(compound.shape[0])) if n >= 2 else 1.0
    return {
        "doubling": np.linalg.det(m + eye),
        "fold": np.linalg.det(m - eye),
        "neimark-sacker": ns,
    }


def _ns_complex(mu):
    """The multiplier nearest the unit circle is one of a complex pair."""
    k = int(np.argmin(np.abs(np.abs(mu) - 1.0)))
    return abs(mu[k].imag) > 1e-9 * max(1.0, abs(mu[k]))


def _locate_event(setup, kind, x_a, x_b, g_a, g_b, index, mu_a, mu_b):
    s = g_a / (g_a - g_b) if g_a != g_b else 0.5
    guess = x_a + s * (x_b - x_a)
    x, ok, step, m = _locate(
        setup.model,
        setup.name,
        jnp.asarray(guess),
        jnp.asarray(setup.periods),
        kind,
        jnp.asarray(setup.tol),
        jnp.asarray(30),
        *setup.rest(),
    )
    x, ok, step, m = np.asarray(x), bool(ok), float(step), np.asarray(m)
    n = len(x) - 1
    low, high = sorted((x_a[n], x_b[n]))
    margin = 0.5 * (high - low) + 1e-12
    if ok and not (low - margin <= x[n] <= high + margin):
        ok = False  # converged to another root, away from this bracket
    if not ok:
        x = guess
        mu = mu_a if abs(s) < 0.5 else mu_b
    else:
        mu = _sorted_eigvals(m)
    return BifurcationEvent(
        kind=kind,
        value=float(x[n]),
        state=_wrapped(setup, x[:n]),
        period=setup.periods,
        multipliers=mu,
        index=index,
        located=ok,
        error=step if ok else math.inf,
    ), x


def _wrapped(setup, y):
    mask = angle_mask(setup.model)
    y = np.array(y, float)
    y[mask] = np.mod(y[mask] + math.pi, 2 * math.pi) - math.pi
    return y


def march(
    setup: _Setup,
    x: np.ndarray,
    tangent: np.ndarray,
    stop: float,
    *,
    ds: float,
    ds_min: float,
    ds_max: float,
    max_points: int,
    halt_on: tuple[str, ...] = (),
    skip_first: tuple[str, ...] = (),
    dlam_max: float = math.inf,
):
    """Follow the branch from x (a solution) along `tangent` until lambda passes `stop`.

    Host loop over jitted corrector calls (one compiled program for every period and
    step); step size halves on failure and grows by 1.5 after an easy step.
    `skip_first` lists test functions not to check on the first interval (a branch
    started at a bifurcation point has det(M - I) = 0 there); `dlam_max` caps a step's
    change of lambda. Returns (xs (N, n + 1), monodromies (N, n, n), multipliers
    (N, n), events, complete, message).
    """
    n = len(x) - 1
    name = setup.name
    start = float(x[n])
    direction = math.copysign(1.0, stop - start)
    xs, ms, events = [x], [], []
    _, _, _, dg0, _ = _solve(setup, x, tangent, 0)
    ms.append(dg0[:, :n] + np.eye(n))
    tests = [_eval_tests(ms[0])]
    mus = [_sorted_eigvals(ms[0])]
    complete, message = False, ""
    where = f"{name}={{:.10g}} (period {setup.periods})"
    while True:
        if len(xs) >= max_points:
            message = (
                f"stopped after {max_points} points at {where.format(xs[-1][n])} before "
                f"reaching {name}={stop:g} (raise max_points)"
            )
            break
        x_pred = xs[-1] + ds * tangent
        x_new, ok, iters, dg, t_new = _solve(setup, x_pred, tangent, 8)
        too_far = ok and (
            np.linalg.norm(x_new - x_pred) > 0.5 * ds + 1e-12
            or abs(x_new[n] - xs[-1][n]) > dlam_max
        )
        if not ok or too_far:
            ds /= 2
            if ds < ds_min:
                message = (
                    f"Newton's method did not converge near {where.format(xs[-1][n])}: "
                    f"step size fell below {ds_min:g}"
                )
                break
            continue
        tangent = t_new
        m = dg[:, :n] + np.eye(n)
        xs.append(x_new)
        ms.append(m)
        tests.append(_eval_tests(m))
        mus.append(_sorted_eigvals(m))
        halted = False
        for kind in EVENT_KINDS:
            if len(xs) == 2 and kind in skip_first:
                continue
            g_a, g_b = tests[-2][kind], tests[-1][kind]
            if np.sign(g_a) == np.sign(g_b) or g_a == 0:
                continue
            if kind == "neimark-sacker" and not (_ns_complex(mus[-2]) and _ns_complex(mus[-1])):
                continue
            event, _ = _locate_event(
                setup, kind, xs[-2], xs[-1], g_a, g_b, len(xs) - 1, mus[-2], mus[-1]
            )
            events.append(event)
            if kind in halt_on:
                halted = True
        if halted:
            complete, message = (
                True,
                f"halted at the {events[-1].kind} at {where.format(events[-1].value)}",
            )
            break
        lam = x_new[n]
        if direction * (lam - stop) >= 0:
            # Finish exactly at stop: Newton in y at lambda = stop from the interpolation.
            prev = xs[-2]
            s = (stop - prev[n]) / (lam - prev[n])
            guess = prev + s * (x_new - prev)
            guess[n] = stop
            x_end, ok_end, _, dg_end, _ = _solve(setup, guess, _e_last(n), 8)
            if ok_end:
                xs[-1] = x_end
                ms[-1] = dg_end[:, :n] + np.eye(n)
                mus[-1] = _sorted_eigvals(ms[-1])
            # An event found in the overshoot beyond stop is not on the branch returned.
            events = [e for e in events if direction * (e.value - stop) <= 0]
            complete, message = True, f"reached {name}={stop:g}"
            break
        if direction * (lam - start) < 0:
            folds = [e for e in events if e.kind == "fold"]
            near = f" at a fold near {name}={folds[-1].value:.10g}" if folds else ""
            message = (
                f"the branch turned back{near} and left the range at "
                f"{where.format(lam)} without reaching {name}={stop:g}"
            )
            break
        if iters <= 3:
            ds = min(ds * 1.5, ds_max)
    return np.stack(xs), np.stack(ms), np.stack(mus), events, complete, message


def make_branch(setup, xs, mus, events, complete, message):
    n = xs.shape[1] - 1
    model = setup.model
    states = np.stack([_wrapped(setup, x[:n]) for x in xs])
    # All p points of the orbit at every branch point (for plots), in one batched call.
    points = orbit_points(model, setup.name, xs[:, n], states, setup.periods, *setup.rest())
    fixed = {k: float(getattr(model, k)) for k in parameter_names(model) if k != setup.name}
    return Branch(
        parameter=setup.name,
        period=setup.periods,
        values=xs[:, n].copy(),
        states=states,
        points=points,
        multipliers=mus,
        stable=np.all(np.abs(mus) < 1.0, axis=1),
        events=tuple(events),
        complete=complete,
        message=message,
        state_names=state_names_of(model),
        fixed=fixed,
        provenance=provenance(
            model, solver=setup.solver, steps_per_period=setup.steps, tol=setup.tol, t0=setup.t0
        ),
    )


def check_parameter(model, parameter):
    names = parameter_names(model)
    if parameter not in names:
        raise InputError(
            f"parameter must be one of {type(model).__name__}'s parameters "
            f"({', '.join(names)}), got {parameter!r}"
        )


def _check_positive(name, value, allow_none=True):
    if value is None and allow_none:
        return
    if not (isinstance(value, int | float) and value > 0 and math.isfinite(value)):
        raise InputError(f"{name} must be a finite number > 0, got {value!r}")


def continue_orbit(
    model,
    orbit,
    parameter: str,
    stop: float,
    *,
    period: int | None = None,
    ds: float | None = None,
    ds_min: float = 1e-9,
    ds_max: float | None = None,
    max_points: int = 500,
    tol: float = 1e-10,
    halt_on: tuple[str, ...] = (),
    t0: float = 0.0,
    solver=DEFAULT_SOLVER,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    precision: str = "float64",
) -> Branch:
    """Continue a periodic orbit in one parameter, from the model's value to `stop`.

    **Arguments:**

    - `model`: a driven model with scalar parameters; the branch starts at its value
      of `parameter`.
    - `orbit`: a `PeriodicOrbit` (from `find_orbits`) or a state near one, shape (n,).
    - `parameter`: the name of the continued parameter, e.g. "A".
    - `stop`: the parameter value to reach.
    - `period`: the orbit's period, needed when `orbit` is a state (default: the
      orbit's).
    - `ds`: the first arclength step in (state, parameter) space (default
      |stop - start| / 100); `ds_min` (default 1e-9), `ds_max` (default
      |stop - start| / 20).
    - `max_points`: at most this many branch points (default 500).
    - `tol`: Newton's tolerance on max |G| (default 1e-10; the residual floor of P^p is
      ~1e-14 for p = 1 and ~1e-12 at p = 64).
    - `halt_on`: event kinds after which to stop (e.g. ("doubling",)).
    - `t0`, `solver`, `steps_per_period`: the section phase and the fixed-step method.
    - `precision`: "float64" only; "float32" is refused.

    **Returns:** a `Branch`; `complete` is False when Newton's method failed, the
    branch turned back (a fold) and left the range at the start, or `max_points` ran
    out, with `message` saying which and where; the part found so far is returned.

    **Raises:** `ValueError` for bad arguments, float32, or when `orbit` does not
    converge to a periodic orbit at the start.
    """
    require_float64(precision, "continue_orbit")
    model = _check_scalar_model(model, "continue_orbit")
    check_parameter(model, parameter)
    n = len(state_names_of(model))
    if isinstance(orbit, PeriodicOrbit):
        period = orbit.period if period is None else period
        y = np.asarray(orbit.state, float)
    else:
        y = np.asarray(orbit, float)
        if period is None:
            raise InputError("period is required when orbit is a state, got period=None")
    if y.shape != (n,) or not np.all(np.isfinite(y)):
        raise InputError(
            f"orbit must be a PeriodicOrbit or a finite state of shape ({n},), got {y.shape}"
        )
    if int(period) != period or period < 1:
        raise InputError(f"period must be an integer >= 1, got {period!r}")
    start = float(getattr(model, parameter))
    if not math.isfinite(stop) or stop == start:
        raise InputError(
            f"stop must be a finite value other than the start {parameter}={start:g}, got {stop!r}"
        )
    for name_, value in (("ds", ds), ("ds_max", ds_max), ("ds_min", ds_min), ("tol", tol)):
        _check_positive(name_, value)
    if int(max_points) != max_points or max_points < 2:
        raise InputError(f"max_points must be an integer >= 2, got {max_points!r}")
    for kind in halt_on:
        if kind not in EVENT_KINDS:
            raise InputError(
                f"halt_on entries must be among {', '.join(EVENT_KINDS)}, got {kind!r}"
            )
    span = abs(stop - start)
    ds = span / 100 if ds is None else ds
    ds_max = span / 20 if ds_max is None else ds_max
    setup = _Setup(model, parameter, int(period), tol, solver, int(steps_per_period), t0)
    x, ok, _, _, tangent = _solve(setup, np.append(y, start), _e_last(n), 30)
    if not ok:
        raise ConvergenceError(
            f"the state given is not on a period-{period} orbit at {parameter}={start:g}: "
            "Newton's method did not converge from it; start from an orbit of "
            "jaxpend.find_orbits, or nearer the attractor"
        )
    if math.copysign(1.0, tangent[n]) != math.copysign(1.0, stop - start):
        tangent = -tangent
    xs, _, mus, events, complete, message = march(
        setup,
        x,
        tangent,
        stop,
        ds=ds,
        ds_min=ds_min,
        ds_max=ds_max,
        max_points=int(max_points),
        halt_on=tuple(halt_on),
    )
    return make_branch(setup, xs, mus, events, complete, message)
