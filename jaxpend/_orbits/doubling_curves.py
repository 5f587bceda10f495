"""`doubling_curves`: the first period doublings over a grid of a second parameter.

It follows the first doublings over a grid of a second parameter
(A_1(omega), A_2(omega)) in batched solves: every member marches in the first
parameter with natural-parameter Newton steps on a fixed grid, its first sign change
of det(M + I) is the bracket, and one vmapped Newton on the augmented system locates
all members at once. Members are independent; one whose Newton step fails (a fold in
the first parameter, a branch that leaves) gets NaN from there on.
"""

import dataclasses
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._core.errors import InputError
from .._core.labelled import attach, to_dataset
from .._integration.stepping import DEFAULT_SOLVER, DEFAULT_STEPS_PER_PERIOD
from ..models._base import state_names_of
from .continuation import check_parameter
from .corrector import corrector, locate, test_function
from .labels import curves_labels, provenance
from .shooting import (
    _check_scalar_model,
    _residual,
    _transient,
    angle_mask,
    orbit_points,
    require_float64,
    with_parameter,
)

__all__ = ["DoublingCurves", "doubling_curves"]


@dataclasses.dataclass(frozen=True)
class DoublingCurves:
    """Doubling points lambda_k over a grid of a second parameter.

    - `parameter`: the first parameter (e.g. "A"); `over`: the second (e.g. "omega"),
      with `values` (m,).
    - `curves`: (levels, m): the k-th doubling of the attractor's orbit at each value,
      NaN where it was not found before `stop` (or Newton failed).
    - `periods`: (levels, m): the period that doubles there.
    - `located`: (levels, m) bool.
    """

    parameter: str
    over: str
    values: np.ndarray
    curves: np.ndarray
    periods: np.ndarray
    located: np.ndarray
    message: str
    provenance: dict = dataclasses.field(default_factory=dict)

    def arrays(self) -> dict:
        """Everything as numpy arrays, for `np.savez`, with the Dataset's description."""
        out = {
            "parameter": np.array(self.parameter),
            "over": np.array(self.over),
            self.over: self.values,
            "curves": self.curves,
            "periods": self.periods,
            "located": self.located,
        }
        return attach(out, curves_labels(self))

    def to_xarray(self):
        """The curves as an `xarray.Dataset` over (`level`, the second parameter).

        **Raises:** `MissingExtraError` without the extra `jaxpend[xarray]`.
        """
        return to_dataset(self.arrays())


def _member_models(model, over, values):
    models = jax.tree_util.tree_map(lambda leaf: jnp.broadcast_to(leaf, values.shape), model)
    return with_parameter(models, over, jnp.asarray(values))


@eqx.filter_jit
def _march_batch(
    models, name, x0, tangent0, periods, stop, ds0, ds_max, tol, max_steps, solver, steps, t0
):
    """Batched pseudo-arclength march, each member on its own, until det(M + I) changes
    sign (a doubling), lambda passes stop, or the step falls below 1e-9 x ds0.

    The host-side `march` of `_continuation.py` written as one vmapped `while_loop`
    (members that finished are frozen by the batching rule's select): step halves on
    a failed corrector, grows 1.5x after an easy one. Returns per member whether a sign
    change was found and the bracket (x before, x after, g before, g after).
    """
    n = x0.shape[1] - 1

    def g_of(dg):
        return test_function(dg[:, :n] + jnp.eye(n, dtype=dg.dtype), "doubling")

    def one(model, x, tangent, p):
        direction = jnp.sign(stop - x[n])
        lam_start = x[n]
        _, _, _, _, dg, _ = corrector(model, name, x, tangent, p, tol, 0, solver, steps, t0)
        zero = jnp.zeros((), x.dtype)

        def cond(c):
            return ~c["done"]

        def body(c):
            x_pred = c["x"] + c["ds"] * c["t"]
            x_new, ok, it, _, dg, t_new = corrector(
                model, name, x_pred, c["t"], p, tol, 8, solver, steps, t0
            )
            ok = ok & (jnp.linalg.norm(x_new - x_pred) <= 0.5 * c["ds"] + 1e-12)
            g = g_of(dg)
            crossed = ok & (jnp.sign(g) != jnp.sign(c["g"]))
            passed = ok & (direction * (x_new[n] - stop) >= 0)
            # A branch that turns back at a fold and leaves at the start: no doubling.
            left = ok & (direction * (x_new[n] - lam_start) < 0)
            crossed = crossed & ~left
            bracket = jax.tree_util.tree_map(
                lambda new, old: jnp.where(crossed, new, old),
                (c["x"], x_new, c["g"], g),
                c["bracket"],
            )
            grow = jnp.where(it <= 3, jnp.minimum(1.5 * c["ds"], ds_max), c["ds"])
            ds = jnp.where(ok, grow, 0.5 * c["ds"])
            k = c["k"] + 1
            done = crossed | passed | left | (ds < 1e-9 * ds0) | (k >= max_steps)
            return dict(
                x=jnp.where(ok, x_new, c["x"]),
                t=jnp.where(ok, t_new, c["t"]),
                g=jnp.where(ok, g, c["g"]),
                ds=ds,
                k=k,
                done=done,
                found=c["found"] | crossed,
                bracket=bracket,
            )

        carry = dict(
            x=x,
            t=tangent,
            g=g_of(dg),
            ds=ds0,
            k=jnp.asarray(0),
            done=jnp.asarray(False),
            found=jnp.asarray(False),
            bracket=(x, x, zero, zero),
        )
        out = jax.lax.while_loop(cond, body, carry)
        return out["found"], out["bracket"]

    return jax.vmap(one)(models, x0, tangent0, periods)


@eqx.filter_jit
def _start_batch(models, name, x, periods, tol, solver, steps, t0):
    """Newton at fixed lambda from each member's state, and the tangent along +lambda."""
    n = x.shape[1] - 1
    e_last = jnp.zeros(n + 1, x.dtype).at[n].set(1.0)

    def one(model, x, p):
        x, ok, _, _, _, t = corrector(model, name, x, e_last, p, tol, 30, solver, steps, t0)
        return x, ok, t

    return jax.vmap(one)(models, x, periods)


@eqx.filter_jit
def _locate_batch(models, name, guesses, periods, tol, solver, steps, t0):
    return jax.vmap(lambda m, x, p: locate(m, name, x, p, "doubling", tol, 30, solver, steps, t0))(
        models, guesses, periods
    )


@eqx.filter_jit
def _switch_batch(models, name, x_star, monodromies, periods, h, tol, solver, steps, t0):
    """Batched branch switching: a point on each member's period-2p branch, its tangent,
    and whether it is genuinely new (P^p(y) != y there)."""
    n = x_star.shape[1] - 1

    def one(model, x, m, p):
        mu, vectors = jnp.linalg.eig(m)
        k = jnp.argmin(jnp.abs(mu + 1.0))
        v = jnp.real(vectors[:, k])
        v = v / jnp.linalg.norm(v)
        tangent = jnp.append(v, 0.0)
        x_new, ok, _, _, _, t_new = corrector(
            model, name, x + h * tangent, tangent, 2 * p, tol, 20, solver, steps, t0
        )
        old = _residual(with_parameter(model, name, x_new[n]), x_new[:n], p, solver, steps, t0)[0]
        return x_new, t_new, ok & (jnp.max(jnp.abs(old)) > 1e3 * tol)

    return jax.vmap(one)(models, x_star, monodromies, periods)


def doubling_curves(
    model,
    parameter: str,
    start: float,
    stop: float,
    over: str,
    values,
    *,
    levels: int = 2,
    period: int | None = None,
    y0=None,
    transient: int = 500,
    ds: float | None = None,
    max_steps: int = 400,
    h: float = 1e-4,
    tol: float = 1e-10,
    t0: float = 0.0,
    solver=DEFAULT_SOLVER,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    precision: str = "float64",
) -> DoublingCurves:
    """The first `levels` doublings in `parameter` for each value of `over`, batched.

    **Arguments:**

    - `model`: a driven model with scalar parameters.
    - `parameter`, `start`, `stop`: the parameter continued and its range, e.g. "A",
      1.0, 1.5.
    - `over`, `values`: the second parameter and its grid, e.g. "omega", (m,).
    - `levels`: how many doublings per member (default 2: A_1 and A_2).
    - `period`: follow only members whose attractor at `start` has this period
      (default None: whatever period <= 8 it has; the curves then mix orbits).
    - `y0`, `transient`: the run to each member's attractor at `start` (defaults: the
      model's initial state, 500 periods).
    - `ds`, `max_steps`: the first arclength step (default |stop - start| / 100, it
      adapts) and the most steps per member and level (default 400).
    - `h`, `tol`, `t0`, `solver`, `steps_per_period`, `precision`: as for `cascade`.

    **Returns:** a `DoublingCurves`; NaN where a member's attractor at `start` has no
    period <= 8, or no doubling was found before `stop`.

    **Raises:** `ValueError` for bad arguments or float32.
    """
    require_float64(precision, "doubling_curves")
    model = _check_scalar_model(model, "doubling_curves")
    check_parameter(model, parameter)
    check_parameter(model, over)
    if over == parameter:
        raise InputError(f"over must differ from parameter, got {over!r} for both")
    values = np.asarray(values, float)
    if values.ndim != 1 or not values.size or not np.all(np.isfinite(values)):
        raise InputError(f"values must be a finite 1-D array, got shape {values.shape}")
    if int(levels) != levels or levels < 1:
        raise InputError(f"levels must be an integer >= 1, got {levels!r}")
    n = len(state_names_of(model))
    m = len(values)
    steps = int(steps_per_period)
    span = abs(stop - start)
    ds = span / 100 if ds is None else float(ds)
    y0 = np.asarray(getattr(model, "initial_state", ()) if y0 is None else y0, float)
    models = _member_models(with_parameter(model, parameter, float(start)), over, values)
    # The attractor of each member at start, and its period (<= 8).
    landed = _transient(models, np.tile(y0, (m, 1)), int(transient), solver, steps, t0)
    points = orbit_points(models, None, None, landed, 9, solver, steps, t0)
    mask = angle_mask(model)
    delta = points[:, 1:] - points[:, :1]
    delta = np.where(mask, np.mod(delta + math.pi, 2 * math.pi) - math.pi, delta)
    repeats = np.max(np.abs(delta), axis=2) < 1e-7
    periods = np.where(repeats.any(axis=1), np.argmax(repeats, axis=1) + 1, 0)
    curves = np.full((levels, m), np.nan)
    period_out = np.zeros((levels, m), int)
    located = np.zeros((levels, m), bool)
    p = np.maximum(periods, 1)
    tol_j = jnp.asarray(tol)
    x0 = np.concatenate([points[:, 0], np.full((m, 1), float(start))], axis=1)
    x, ok, tangent = (
        np.asarray(a)
        for a in _start_batch(
            models, parameter, jnp.asarray(x0), jnp.asarray(p), tol_j, solver, steps, t0
        )
    )
    alive = (periods > 0) & ok
    if period is not None:
        alive &= periods == period
    tangent = tangent * math.copysign(1.0, stop - start)
    ds_level = ds
    for level in range(int(levels)):
        found, (xa, xb, ga, gb) = _march_batch(
            models,
            parameter,
            jnp.asarray(x),
            jnp.asarray(tangent),
            jnp.asarray(p),
            jnp.asarray(float(stop)),
            jnp.asarray(ds_level),
            jnp.asarray(max(ds, 0.05)),
            tol_j,
            jnp.asarray(int(max_steps)),
            solver,
            steps,
            t0,
        )
        found = np.asarray(found) & alive
        xa, xb, ga, gb = (np.asarray(a) for a in (xa, xb, ga, gb))
        s = np.where(ga != gb, ga / np.where(ga != gb, ga - gb, 1.0), 0.5)[:, None]
        guess = np.where(found[:, None], xa + s * (xb - xa), x)
        x_loc, ok, _, mono = _locate_batch(
            models, parameter, jnp.asarray(guess), jnp.asarray(p), tol_j, solver, steps, t0
        )
        x_loc, ok, mono = np.asarray(x_loc), np.asarray(ok) & found, np.asarray(mono)
        low, high = np.minimum(xa[:, n], xb[:, n]), np.maximum(xa[:, n], xb[:, n])
        ok &= (x_loc[:, n] >= low - 1e-9) & (x_loc[:, n] <= high + 1e-9)
        curves[level] = np.where(ok, x_loc[:, n], np.nan)
        period_out[level] = np.where(ok, p, 0)
        located[level] = ok
        alive = ok
        if level + 1 == levels or not alive.any():
            break
        x_new, tangent, switched = (
            np.asarray(a)
            for a in _switch_batch(
                models,
                parameter,
                jnp.asarray(np.where(ok[:, None], x_loc, x)),
                jnp.asarray(mono),
                jnp.asarray(p),
                float(h),
                tol_j,
                solver,
                steps,
                t0,
            )
        )
        alive &= switched
        x, p, ds_level = x_new, 2 * p, h
    message = ", ".join(
        f"level {k + 1}: {int(located[k].sum())} of {m} located" for k in range(int(levels))
    )
    made = provenance(
        model,
        solver=solver,
        steps_per_period=steps,
        transient=int(transient),
        tol=tol,
        t0=t0,
        levels=int(levels),
    )
    return DoublingCurves(parameter, over, values, curves, period_out, located, message, made)
