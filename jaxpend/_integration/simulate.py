"""`simulate`: a whole batch of trajectories, saved at requested times.

How the batch stays fast and independent (see `docs/design.md` for the measurements):

- Default, constant steps: `dt0 = T / steps_per_period` with T the drive period. When
  every member shares T (omega is a scalar) the whole batch is stepped as one state by
  the plain loop of `_fixed_steps.py` (Dopri8 and its dense output, without
  `diffeqsolve`'s tracing cost): one step size for all, which is a constant of the
  method and not chosen from any member's state, so no member can influence another.
  This path imports no diffrax (`_runge_kutta.py` says why), and splits the batch over
  the local devices, each computing its own members with the same arithmetic.
- An adaptive `stepsize_controller`, or a batched omega: a shared adaptive step would
  couple the members (a chaotic member moved by 21 rad at t = 200 between two batch
  compositions), so `diffeqsolve` is vmapped over the flattened batch and every member
  gets its own step sizes (`_diffeqsolve.py`). That is slower (docs/design.md) but exact
  in its independence.
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from .._core.defaults import DEFAULT_STEPS_PER_PERIOD, MAX_STEPS_LIMIT
from .._core.errors import InputError
from .._core.memory import check_fits_in_memory
from .._core.precision import resolve_dtype
from .._core.status import mask_failed, status_of
from .._numerics.runge_kutta import DOPRI8, Dopri8, state_shaped
from ..models import batch_shape, cast_model
from ..models._base import state_names_of
from .fixed_steps import constant_step_plan, solve_constant_steps
from .lanes import lane_layout, padded_batch, unpadded

__all__ = ["Simulation", "simulate", "initial_state", "batched_initial_state"]


class Simulation(eqx.Module):
    """A batch of trajectories, like diffrax's `Solution`.

    - `ts`: save times, shape (n_save,).
    - `ys`: states, shape (*batch, n_save, n), component last: (theta, theta') or (x, v).
    - `stats`: dict with `num_steps`, shape batch.
    - `status`: int per member, shape batch: 0 ok, 1 non-finite, 2 max_steps reached
      (see `jaxpend.STATUS_NAMES`). Failed members hold NaN; the others are untouched.
    - `precision`: "float64" or "float32"; `provenance`: how it was computed, as
      (name, value) pairs (`solver`, `steps_per_period` or `stepsize_controller`), for
      the Dataset's attributes.
    """

    ts: Float[Array, " n_save"]
    ys: Float[Array, "*batch n_save n"]
    stats: dict
    status: Int[Array, "*batch"]
    precision: str = eqx.field(static=True)
    provenance: tuple = eqx.field(static=True, default=())

    def arrays(self, model=None, *, axes=None) -> dict:
        """The trajectories as numpy arrays, as `jaxpend simulate` writes them, with the
        description of their Dataset (see `to_xarray`)."""
        from .labels import simulation_arrays

        return simulation_arrays(self, model, axes=axes)

    def to_xarray(self, model=None, *, axes=None):
        """The trajectories as an `xarray.Dataset`: `ys` over (*batch, `time`,
        `component`), `status` over the batch.

        **Arguments:** `model`: the model simulated (its units; each batch axis along
        which one parameter varies is named after it, with its values, and the scalar
        parameters are attributes); `axes`: the batch's axes {name: values} in order
        instead (a flat batch of their product is reshaped to them). Without either
        the batch axes are `member` (`member_0`, ...).

        **Raises:** `MissingExtraError` without the extra `jaxpend[xarray]`.
        """
        from .._core.labelled import to_dataset

        return to_dataset(self.arrays(model, axes=axes))


def initial_state(y0, dtype=None, n: int = 2) -> Array:
    """Stack an initial state `(theta0, v0)` (each a scalar or an array) into (n, *batch).

    An array whose first axis has length n is taken to be already stacked.
    """
    parts, stacked = _initial_state_parts(y0, n)
    if not stacked:
        return jnp.stack(jnp.broadcast_arrays(*(jnp.asarray(c, dtype) for c in parts)))
    return jnp.asarray(parts[0], dtype)


def _state_size(model) -> int:
    return len(state_names_of(model)) if hasattr(model, "drive_period") else 2


def _default_state(model, y0):
    """`y0`, or the model's own default initial state when None."""
    if y0 is not None:
        return y0
    initial = tuple(getattr(model, "initial_state", ()) or ())
    if not initial:
        raise InputError(f"y0 is required: {type(model).__name__} has no initial_state")
    return initial


def batched_initial_state(model, y0, dtype) -> tuple[Array, tuple[int, ...]]:
    """`initial_state(y0)` broadcast with the model's parameters: (n, *batch) and batch.

    `y0` None means the model's `initial_state`.

    **Raises:** `ValueError` for a malformed or non-finite initial state (concrete values).
    """
    n = _state_size(model)
    y0 = initial_state(_default_state(model, y0), dtype, n)
    _check_finite([y0])
    shape = jnp.broadcast_shapes(batch_shape(model), y0.shape[1:])
    leading = (1,) * (len(shape) - (y0.ndim - 1))
    y0 = jnp.broadcast_to(y0.reshape((n, *leading, *y0.shape[1:])), (n, *shape))
    return y0, shape


def _initial_state_parts(y0, n: int) -> tuple[list, bool]:
    """The components of `y0` as given, and whether it is already stacked; its shape is
    checked against the state's n components."""
    if isinstance(y0, tuple | list):
        if len(y0) != n:
            raise InputError(
                f"y0 must have {n} components (one per state component), got {len(y0)} items"
            )
        return list(y0), False
    if jnp.ndim(y0) == 0 or jnp.shape(y0)[0] != n:
        raise InputError(
            f"y0 must have shape ({n}, *batch) or be a tuple of {n} components, got shape "
            f"{jnp.shape(y0)}"
        )
    return [y0], True


def _check_finite(parts) -> None:
    """Refuse non-finite values among concrete parts (tracers inside jit are skipped)."""
    hosts = []
    for part in parts:
        try:
            hosts.append(np.asarray(part))
        except Exception:  # a tracer inside jit: nothing to check on the host
            return
    bad = np.concatenate([h[~np.isfinite(h)].reshape(-1) for h in hosts])
    if bad.size:
        raise InputError(
            f"y0 must be finite, got {bad[0]!r} among its {sum(h.size for h in hosts)} values"
        )


def _save_times(t0, t1, ts, n_save):
    if ts is None:
        if isinstance(n_save, bool) or int(n_save) != n_save or n_save < 2:
            raise InputError(f"n_save must be an integer >= 2, got {n_save!r}")
        n_save = int(n_save)
        ts = np.linspace(t0, t1, n_save)
    ts = np.asarray(ts, dtype=float)
    if ts.ndim != 1 or ts.size < 1 or not np.all(np.isfinite(ts)):
        raise InputError(f"ts must be a non-empty 1-D array of finite times, got {ts!r}")
    if np.any(np.diff(ts) < 0) or ts[0] < t0 or ts[-1] > t1:
        raise InputError(f"ts must be non-decreasing and inside [t0, t1] = [{t0}, {t1}]")
    return ts


def simulate(
    model: eqx.Module,
    y0=None,
    t0: float = 0.0,
    t1: float = 200.0,
    *,
    ts=None,
    n_save: int = 20000,
    solver=None,
    stepsize_controller=None,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    dt0: float | None = None,
    max_steps: int | None = None,
    precision: str = "float64",
) -> Simulation:
    """Integrate a batch of models from t0 to t1, saving at `ts`.

    **Arguments:**

    - `model`: any `DrivenModel` (or the undriven `SpringOscillator`); array
      parameters make a batch.
    - `y0`: initial state, a tuple of its components (scalars or arrays), or an array
      of shape (n, *batch). Default: the model's `initial_state` ((0.5, 0) for the
      pendulum, the paper's).
    - `t0`, `t1`: time span in s (default 0 to 200, the paper's).
    - `ts`: save times; default `n_save` (20000) evenly spaced times in [t0, t1].
    - `solver`: a diffrax solver; default (None) Dopri8, the same arithmetic as
      `diffrax.Dopri8()` (without importing diffrax on the constant-step path).
    - `stepsize_controller`: a diffrax step-size controller; default (None) constant
      steps `dt0 = T / steps_per_period` with T the drive period (or the oscillator's
      period), as `diffrax.ConstantStepSize()`. Pass e.g.
      `diffrax.PIDController(rtol=1e-8, atol=1e-8)` for adaptive steps; each member then
      gets its own.
    - `steps_per_period`: default 32; error at most 2.4e-9 at t = 200 on the paper's
      problem (A in [1.30, 1.40], median 3.9e-10; docs/design.md).
    - `dt0`: overrides `T / steps_per_period`.
    - `max_steps`: default: the constant-step count, or 100000 for adaptive steps.
    - `precision`: "float64" (default) or "float32".

    With constant steps shared by the batch, every member is computed by the same loop
    code, so its results are the same to the last bit whatever its batch mates, their
    number and the device count (for parameters given the same way: per member, or one
    value shared by the batch): the batch is padded to a multiple of 8 members and at
    least 16, and split over the local devices (`jax.local_devices()`) where each gets
    at least 16.

    **Returns:** a `Simulation`.

    **Raises:** `ValueError` for bad arguments (naming the argument and the value), and
    before any work for a result that would not fit in the available host memory.
    """
    dtype = resolve_dtype(precision)
    if not math.isfinite(t0) or not math.isfinite(t1) or not t1 > t0:
        raise InputError(f"need finite t0 < t1, got t0={t0!r}, t1={t1!r}")
    if int(steps_per_period) != steps_per_period or steps_per_period < 1:
        raise InputError(f"steps_per_period must be an integer >= 1, got {steps_per_period!r}")
    if max_steps is not None and (
        isinstance(max_steps, bool) or int(max_steps) != max_steps or max_steps < 1
    ):
        raise InputError(f"max_steps must be an integer >= 1 or None, got {max_steps!r}")
    save_ts = _save_times(t0, t1, ts, n_save)
    # Everything up to the call of `_integrate` runs on the host with numpy: each eager
    # jnp operation would be a small XLA program of its own, 10-15 ms apiece to trace
    # and load even from the compilation cache (about 0.3 s per simulate call).
    y0, y0_shape = _checked_initial_state(_default_state(model, y0), dtype, _state_size(model))
    shape = jnp.broadcast_shapes(batch_shape(model), y0_shape)
    members, itemsize = math.prod(shape), np.dtype(dtype).itemsize
    # The saved states are held twice at the peak (the loop's buffer and its transpose).
    check_fits_in_memory(
        2 * members * save_ts.size * 2 * itemsize,
        f"{members} members x {save_ts.size} saved times x 2 x {itemsize} B, "
        "held twice while it is computed",
        advice="use fewer members or fewer save times",
    )
    period = _natural_period(model)
    adaptive = _is_adaptive(stepsize_controller)
    if dt0 is None:
        dt0 = period / steps_per_period
    elif not (math.isfinite(dt0) and dt0 > 0):
        raise InputError(f"dt0 must be finite and > 0, got {dt0!r}")
    dt0 = np.asarray(dt0, dtype)
    needed = int(math.ceil((t1 - t0) / float(dt0.min()))) + 2
    if max_steps is None:
        if not adaptive and needed > MAX_STEPS_LIMIT:
            raise InputError(
                f"t1 - t0 = {t1 - t0:g} s takes {needed:.3g} steps of dt0 = "
                f"{float(dt0.min()):g} s; at most {MAX_STEPS_LIMIT} are allowed: "
                "shorten [t0, t1] or take larger steps"
            )
        # Rounded up to a power of two: max_steps is static, so this keeps nearby spans on
        # one compiled program; with SaveAt(ts) it bounds the loop but allocates nothing.
        max_steps = 100_000 if adaptive else 1 << (needed - 1).bit_length()
    elif max_steps > MAX_STEPS_LIMIT:
        raise InputError(f"max_steps must be <= {MAX_STEPS_LIMIT}, got {max_steps!r}")

    shared_step = not adaptive and dt0.ndim == 0
    n_steps, step_of_save, on_grid = (
        constant_step_plan(t0, t1, float(dt0), save_ts) if shared_step else (0, None, False)
    )
    # The plain loop of _fixed_steps.py serves explicit Runge-Kutta solvers; others
    # (implicit, multistep) keep diffeqsolve, which knows their root finders' failures.
    stepping, spread, padded = None, None, members
    if shared_step and n_steps <= max_steps and _is_explicit(solver):
        method, max_steps = ("on_grid" if on_grid else "constant"), None
        stepping = _stepping_of(solver)
        padded, spread = lane_layout(members)
    else:
        method = "shared" if shared_step else "each"
        solver, stepsize_controller = _diffeqsolve_defaults(solver, stepsize_controller)
    ys, num_steps, status = _integrate(
        model,
        y0,
        np.asarray(t0, dtype),
        np.asarray(t1, dtype),
        dt0,
        np.asarray(save_ts, dtype),
        step_of_save,
        np.asarray(n_steps, np.int32),
        solver,
        stepping,
        stepsize_controller,
        max_steps,
        shape,
        np.dtype(dtype),
        method,
        spread,
        padded,
    )
    if adaptive:
        c = stepsize_controller
        control = (
            f"{type(c).__name__}(rtol={getattr(c, 'rtol', None)}, atol={getattr(c, 'atol', None)})"
        )
        how = (("solver", type(solver).__name__), ("stepsize_controller", control))
    else:
        how = (("solver", _solver_name(solver)), ("steps_per_period", int(steps_per_period)))
    return Simulation(
        ts=jnp.asarray(save_ts, dtype),
        ys=ys,
        stats={"num_steps": num_steps},
        status=status,
        precision=precision,
        provenance=how,
    )


def _solver_name(solver) -> str:
    return "Dopri8" if solver is None or isinstance(solver, Dopri8) else type(solver).__name__


def _is_adaptive(controller) -> bool:
    if controller is None:
        return False
    import diffrax  # already imported: the caller made a diffrax controller

    return not isinstance(controller, diffrax.ConstantStepSize)


def _is_explicit(solver) -> bool:
    """Whether the plain constant-step loop can step `solver` (None: the default)."""
    if solver is None or isinstance(solver, Dopri8):
        return True
    import diffrax  # already imported: the caller made a diffrax solver

    return isinstance(solver, diffrax.AbstractERK)


def _stepping_of(solver):
    """What the constant-step loop steps: jaxpend's Dopri8, or a diffrax solver."""
    if solver is None or isinstance(solver, Dopri8):
        return DOPRI8
    from .diffrax_solvers import DiffraxStepping

    return DiffraxStepping(solver)


def _diffeqsolve_defaults(solver, controller):
    """The default solver and controller, as diffrax objects, for `diffeqsolve`."""
    import diffrax

    from .diffrax_solvers import UnrolledDopri8

    if solver is None or isinstance(solver, Dopri8):
        solver = UnrolledDopri8()  # the same method, as a diffrax solver
    return solver, diffrax.ConstantStepSize() if controller is None else controller


def _checked_initial_state(y0, dtype, n: int):
    """`y0` checked on the host like `batched_initial_state`, and its batch shape.

    Python scalars become numpy arrays, so that `jit` traces them rather than compiling
    one program per value; JAX arrays pass through untouched (they may be sharded).
    Nothing is stacked here: that would be an eager XLA program of its own.

    **Raises:** `ValueError` for a malformed or non-finite initial state.
    """
    parts, stacked = _initial_state_parts(y0, n)
    parts = [x if isinstance(x, jax.Array) else np.asarray(x, dtype) for x in parts]
    _check_finite(parts)
    if not stacked:
        return tuple(parts), np.broadcast_shapes(*(p.shape for p in parts))
    return parts[0], parts[0].shape[1:]


def _natural_period(model) -> np.ndarray:
    """The drive period (or an oscillator's own period) of each member, on the host."""
    host = jax.device_get(model)
    period = np.asarray(host.drive_period if hasattr(host, "drive_period") else host.period)
    # One step size serves the batch only when every member has the same period.
    if period.ndim and np.all(period == period.reshape(-1)[0]):
        period = period.reshape(-1)[0]
    return period


def _integrate_program(
    model,
    y0,
    t0,
    t1,
    dt0,
    save_ts,
    step_of_save,
    n_steps,
    solver,
    stepping,
    controller,
    max_steps,
    shape,
    dtype,
    method,
    spread,
    padded,
):
    """One compiled program from the user's model and y0 to the final states and status.

    `method`: "constant" (the plain loop of `stepping`, one shared constant step),
    "on_grid" (the same, every save on a step's end), "shared" (one diffeqsolve of
    `solver` over the batched state) or "each" (diffeqsolve vmapped over members).
    The constant-step paths run the batch flattened and padded to `padded` members
    (`lanes.py`); `spread`: a sharding of that state over devices, or None.
    """
    model = cast_model(model, dtype)
    y0, _ = batched_initial_state(model, y0, dtype)
    if method in ("constant", "on_grid"):
        model, y0 = padded_batch(model, y0, shape, padded)
        if spread is not None:
            y0 = jax.lax.with_sharding_constraint(y0, spread)
        ys, failed = solve_constant_steps(
            state_shaped(model),
            stepping,
            t0,
            t1,
            dt0,
            y0,
            save_ts,
            step_of_save,
            n_steps,
            on_grid=method == "on_grid",
        )
        ys = unpadded(ys, shape)  # (n_save, 2, padded) -> (n_save, 2, *shape)
        num_steps = n_steps
    else:
        from .diffeqsolve import solve_batch, solve_each

        if method == "shared":
            ys, num_steps, failed = solve_batch(
                model, y0, t0, t1, dt0, save_ts, solver, controller, max_steps
            )
        else:
            ys, num_steps, failed = solve_each(
                model, y0, t0, t1, dt0, save_ts, solver, controller, max_steps, shape
            )
    # (n_save, 2, *batch) -> (*batch, n_save, 2)
    ys = jnp.moveaxis(ys, (0, 1), (-2, -1))
    finite = jnp.all(jnp.isfinite(ys), axis=(-2, -1))
    status = status_of(finite, jnp.broadcast_to(failed, shape))
    ys = mask_failed({"ys": ys}, status)["ys"]
    return ys, jnp.broadcast_to(num_steps, shape), status


_integrate = eqx.filter_jit(_integrate_program)
