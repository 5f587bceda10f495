"""Lyapunov spectra in tangent space (Benettin et al. 1980).

## Description

Next to the state y, k tangent vectors w_1..w_k follow the variational equation

    dy/dt = f(t, y),    dw_i/dt = J(t, y) w_i,    J = df/dy,

where J w is computed by forward-mode differentiation (`jax.jvp`) of the model's own
vector field: no Jacobian is written by hand, so any model works. State and tangents are
one pytree `(y, W)` stepped together by the same fixed-step, phase-time loop as every other
jaxpend integration (`_stepping.py`), so members of a batch stay independent and omega may
differ from member to member.

Every `renormalize_every` drive periods (default 1) the tangent vectors are
re-orthonormalised by modified Gram-Schmidt, W = Q R; the stretch factors R_ii are the
growth of the i-th volume direction, and after n renormalisations over the time t_n

    lambda_i = (1 / t_n) sum_j log R_ii^(j)            (Benettin et al. 1980, eq. 12)

which is ChaosTools.jl's `lyapunovspectrum`. sum_i lambda_i is the mean of the trace of J
(Liouville); for the damped pendulum trace J = -beta, so lambda_1 + lambda_2 = -beta
exactly, up to the integration and Gram-Schmidt rounding: a check used by the tests.

## Performance notes

The k tangent pushes are `jax.vmap` of `jax.jvp` over the k vectors with the state
unbatched, so the vector field's primal is evaluated once per stage: the cost of a step
is about (1 + k) field evaluations. Gram-Schmidt is written in `jnp` over the batch
(not `jnp.linalg.qr`, which on CPU runs one LAPACK call per member).

Benettin, G., Galgani, L., Giorgilli, A., Strelcyn, J.-M. (1980). Lyapunov characteristic
exponents for smooth dynamical systems and for Hamiltonian systems; a method for computing
all of them. Meccanica 15, 9-20 and 21-30.
"""

import dataclasses
from collections.abc import Callable

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float, Int

from ._models import cast_model
from ._periods import MAX_PERIOD, detect_period
from ._precision import resolve_dtype
from ._solve import batched_initial_state
from ._status import STATUS_NONFINITE, STATUS_OK
from ._stepping import DEFAULT_SOLVER, DEFAULT_STEPS_PER_PERIOD, PhaseTime, advance_one_period

__all__ = [
    "LyapunovSpectrum",
    "tangent_lyapunov",
    "lyapunov_spectrum_core",
    "Tangent",
    "gram_schmidt",
    "initial_tangents",
    "recentre_shift",
    "LyapunovMapKernel",
]


class LyapunovSpectrum(eqx.Module):
    """The result of `tangent_lyapunov`.

    - `exponents`: (*batch, k), in 1/s, sorted descending (lambda_1 >= lambda_2 ...).
    - `history`: (*batch, periods, k) running estimates after each drive period, in
      Gram-Schmidt order (which is descending once converged), or None unless
      `history=True`. Entries before the first renormalisation are NaN.
    - `theta`, `v`: (*batch, samples) stroboscopic states of the last `samples` periods
      (the same integration; for `detect_period`), theta not wrapped.
    - `status`: (*batch) per-member status (see `jaxpend.STATUS_NAMES`); a failed member
      has NaN exponents.
    - `precision`: "float64" or "float32".
    """

    exponents: Float[Array, "*batch k"]
    history: Float[Array, "*batch periods k"] | None
    theta: Float[Array, "*batch samples"]
    v: Float[Array, "*batch samples"]
    status: Int[Array, "*batch"]
    precision: str = eqx.field(static=True)

    @property
    def lambda_max(self) -> Float[Array, "*batch"]:
        return self.exponents[..., 0]


class Tangent(eqx.Module):
    """Vector field of the state and k tangent vectors: `(y, W) -> (f(t, y), J W)`.

    `y` has shape (n, *batch), `W` has shape (k, n, *batch) (tangent index first).
    `J w` is `jax.jvp` of `vector_field` in y; the vmap over the k tangents leaves the
    primal unbatched, so f is evaluated once.
    """

    vector_field: Callable

    def __call__(self, t, state, args):
        y, tangents = state

        def push(w):
            return jax.jvp(lambda x: self.vector_field(t, x, args), (y,), (w,))

        dy, dw = jax.vmap(push, out_axes=(None, 0))(tangents)
        return dy, dw


def recentre_shift(y: Float[Array, "2 *batch"]) -> Float[Array, "2 *batch"]:  # noqa: F821 (jaxtyping shape)
    """The multiple of 2 pi nearest the angle y[0], as an offset for the whole state.

    Subtracting it keeps the unwrapped angle of a rotating orbit within pi of zero, where
    floats are dense; the pendulum's field is 2 pi-periodic in theta, so the dynamics are
    unchanged (up to the rounding of 2 pi n, a perturbation of the orbit of ~1e-16 n).
    """
    two_pi = jnp.asarray(2 * jnp.pi, y.dtype)
    shift = two_pi * jnp.round(y[0] / two_pi)
    return jnp.stack([shift, jnp.zeros_like(shift)])


def gram_schmidt(tangents: Float[Array, "k n *batch"]) -> tuple[Array, Array]:
    """Modified Gram-Schmidt over the batch, with one re-orthogonalisation pass.

    **Returns:** `(Q, r)` with Q of the input's shape (orthonormal columns per member)
    and r (k, *batch) the diagonal of R (> 0). The second pass ("twice is enough",
    Giraud et al. 2005) keeps Q orthonormal to rounding even when the tangents have
    nearly aligned, as they do after a period of strong contraction.
    """
    k = tangents.shape[0]
    basis = []
    norms = []
    for i in range(k):
        w = tangents[i]
        for _ in range(2):
            for q in basis:
                w = w - jnp.sum(q * w, axis=0)[None] * q
        norm = jnp.sqrt(jnp.sum(w * w, axis=0))
        basis.append(w / norm[None])
        norms.append(norm)
    return jnp.stack(basis), jnp.stack(norms)


def initial_tangents(n: int, k: int, shape: tuple[int, ...], dtype) -> Array:
    """k orthonormal vectors in R^n, the same for every member, shape (k, n, *shape).

    A generic orthonormal frame (the Q of a fixed, dense matrix), not the coordinate axes:
    a coordinate axis can be an invariant direction (an eigenvector of a diagonal system),
    on which Gram-Schmidt would never rotate it toward the most expanding direction.
    """
    if not 1 <= k <= n:
        raise ValueError(f"k must be in [1, n] = [1, {n}], got {k}")
    index = jnp.arange(n * k, dtype=dtype).reshape(k, n)
    frame = jnp.cos(1.0 + 0.7 * index) + jnp.eye(k, n, dtype=dtype)
    q, _ = gram_schmidt(frame)
    q = q.reshape((k, n) + (1,) * len(shape))
    return jnp.broadcast_to(q, (k, n, *shape)).astype(dtype)


def lyapunov_spectrum_core(
    vector_field: Callable,
    period: Float[Array, "*batch"],
    y0: Float[Array, "n *batch"],  # noqa: F821 (jaxtyping shape)
    tangents0: Float[Array, "k n *batch"],
    *,
    transient: int,
    periods: int,
    renormalize_every: int = 1,
    samples: int = 0,
    history: bool = False,
    solver: diffrax.AbstractSolver = DEFAULT_SOLVER,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
):
    """The jit-able core of `tangent_lyapunov`, on arrays; reusable inside a kernel.

    `vector_field(t, y, args)` is driven with drive period `period` (per member).
    Integrates `transient` periods of the state alone, then `periods` periods of state and
    tangents, renormalising every `renormalize_every` periods (it must divide `periods`).

    **Returns:** `(exponents (k, *batch) in Gram-Schmidt order, history (periods, k,
    *batch) or None, ys (samples, n, *batch) stroboscopic states of the last `samples`
    periods, y_final)`.
    """
    state_term = diffrax.ODETerm(PhaseTime(vector_field, period))
    tangent_term = diffrax.ODETerm(PhaseTime(Tangent(vector_field), period))
    dtype = y0.dtype

    def advance_state(j, y):
        return advance_one_period(state_term, solver, steps_per_period, y, j)

    y = jax.lax.fori_loop(0, transient, advance_state, y0)
    log_sum = jnp.zeros(tangents0.shape[:1] + tangents0.shape[2:], dtype)
    # Seconds per renormalisation interval, per member.
    interval = renormalize_every * jnp.broadcast_to(jnp.asarray(period, dtype), y0.shape[1:])

    # The last `samples` states go to a ring buffer in the carry (updated in place), so
    # that one scan body serves every period: the Dopri8 step on (y, W) is compiled once.
    ring = max(samples, 1)
    buffer = jnp.zeros((ring, *y0.shape), dtype)

    def one_period(carry, j):
        y, tangents, log_sum, buffer = carry
        buffer = jnp.where(
            j >= periods - samples,
            jax.lax.dynamic_update_index_in_dim(buffer, y, j % ring, 0),
            buffer,
        )
        y, tangents = advance_one_period(
            tangent_term, solver, steps_per_period, (y, tangents), transient + j
        )
        orthonormal, stretch = gram_schmidt(tangents)
        done = j + 1  # periods of tangent dynamics so far
        renormalize = done % renormalize_every == 0
        tangents = jnp.where(renormalize, orthonormal, tangents)
        log_sum = jnp.where(renormalize, log_sum + jnp.log(stretch), log_sum)
        if not history:
            return (y, tangents, log_sum, buffer), None
        renormalisations = (done // renormalize_every).astype(dtype)
        return (y, tangents, log_sum, buffer), log_sum / (renormalisations * interval)[None]

    carry = (y, tangents0, log_sum, buffer)
    (y, _, log_sum, buffer), estimates = jax.lax.scan(one_period, carry, jnp.arange(periods))
    # Chronological order: the oldest kept state sits at index (periods - samples) % ring.
    ys = jnp.roll(buffer, -((periods - samples) % ring), axis=0)[:samples]
    exponents = log_sum / ((periods // renormalize_every) * interval)[None]
    return exponents, estimates, ys, y


def tangent_lyapunov(
    model: eqx.Module,
    y0=(0.5, 0.0),
    *,
    periods: int = 2000,
    transient: int = 200,
    k: int = 2,
    renormalize_every: int = 1,
    samples: int = 0,
    history: bool = False,
    solver: diffrax.AbstractSolver = DEFAULT_SOLVER,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    precision: str = "float64",
) -> LyapunovSpectrum:
    """Lyapunov spectrum of a driven model in tangent space, for every batch member.

    **Arguments:**

    - `model`: a driven model with a `drive_period` (e.g. `DampedDrivenPendulum`); array
      parameters make a batch (omega may differ per member).
    - `y0`: initial state at t = 0, `(theta0, v0)` or an array (2, *batch).
    - `periods`: drive periods over which the exponents are averaged (default 2000).
    - `transient`: drive periods of the state alone, discarded first (default 200).
    - `k`: number of exponents, 1 or 2 (default 2: the full spectrum of the 2-D field).
    - `renormalize_every`: drive periods between Gram-Schmidt steps (default 1); it must
      divide `periods`.
    - `samples`: stroboscopic states kept from the last periods, for `detect_period`
      (default 0).
    - `history`: also return the running estimate after every period (default False;
      memory batch x periods x k).
    - `solver`, `steps_per_period`: fixed-step method (default Dopri8, 32 steps).
    - `precision`: "float64" (default) or "float32".

    **Returns:** a `LyapunovSpectrum`; exponents in 1/s (time in seconds, not periods).

    **Raises:** `ValueError` for counts out of range. A member whose state or tangents
    become non-finite gets NaN and `STATUS_NONFINITE` (the batch carries on).

    Usable inside `jax.jit` (all counts and flags are static arguments).
    """
    _check(
        periods=periods,
        transient=transient,
        k=k,
        renormalize_every=renormalize_every,
        samples=samples,
        steps_per_period=steps_per_period,
    )
    if k > 2:
        raise ValueError(f"k must be 1 or 2 for a 2-D model, got {k}")
    if periods % renormalize_every:
        raise ValueError(
            f"renormalize_every must divide periods, got renormalize_every={renormalize_every}"
            f" and periods={periods}"
        )
    if samples > periods:
        raise ValueError(f"samples must be <= periods = {periods}, got {samples}")
    dtype = resolve_dtype(precision)
    model = cast_model(model, dtype)
    y0, shape = batched_initial_state(model, y0, dtype)
    exponents, estimates, theta, v, status = _tangent_lyapunov(
        model,
        y0,
        k,
        transient,
        periods,
        renormalize_every,
        samples,
        history,
        solver,
        steps_per_period,
    )
    return LyapunovSpectrum(
        exponents=exponents, history=estimates, theta=theta, v=v, status=status, precision=precision
    )


@eqx.filter_jit
def _tangent_lyapunov(
    model, y0, k, transient, periods, renormalize_every, samples, history, solver, steps_per_period
):
    shape = y0.shape[1:]
    period = jnp.broadcast_to(model.drive_period, shape)
    tangents0 = initial_tangents(2, k, shape, y0.dtype)
    exponents, estimates, ys, y_final = lyapunov_spectrum_core(
        model,
        period,
        y0,
        tangents0,
        transient=transient,
        periods=periods,
        renormalize_every=renormalize_every,
        samples=samples,
        history=history,
        solver=solver,
        steps_per_period=steps_per_period,
    )
    exponents = jnp.moveaxis(exponents, 0, -1)  # (*batch, k)
    finite = jnp.all(jnp.isfinite(exponents), axis=-1) & jnp.all(jnp.isfinite(y_final), axis=0)
    exponents = jnp.where(finite[..., None], -jnp.sort(-exponents, axis=-1), jnp.nan)
    if estimates is not None:
        estimates = jnp.moveaxis(estimates, (0, 1), (-2, -1))  # (*batch, periods, k)
    theta = jnp.moveaxis(ys[:, 0], 0, -1)
    v = jnp.moveaxis(ys[:, 1], 0, -1)
    status = jnp.where(finite, STATUS_OK, STATUS_NONFINITE).astype(jnp.int32)
    return exponents, estimates, theta, v, status


def _check(**counts):
    minimum = {"transient": 0, "samples": 0}
    for name, value in counts.items():
        low = minimum.get(name, 1)
        if isinstance(value, bool) or int(value) != value or value < low:
            raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")


@dataclasses.dataclass(frozen=True)
class LyapunovMapKernel:
    """A sweep kernel `kernel(model, y0) -> {"lambda_max", "lambda_2", "period"}`.

    For `jaxpend._sweep.run_sweep`: `model` with 1-D parameters of length n, `y0` (2, n);
    returns the two exponents (n,) and the stroboscopic period (n,) int32 (0 = none),
    detected by `detect_period` on the last `samples` states of the same integration
    (default min(periods, 128); periods up to min(64, samples - 1)). Pure and jit-able;
    frozen, so equal kernels hash equal and share one compile.
    """

    periods: int = 500
    transient: int = 200
    samples: int | None = None
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD
    solver: diffrax.AbstractSolver = DEFAULT_SOLVER

    def __post_init__(self):
        _check(
            periods=self.periods, transient=self.transient, steps_per_period=self.steps_per_period
        )
        if not 2 <= self.n_samples <= self.periods:
            raise ValueError(
                f"samples must be in [2, periods = {self.periods}], got {self.samples}"
            )

    @property
    def n_samples(self) -> int:
        return min(self.periods, 2 * MAX_PERIOD) if self.samples is None else self.samples

    outputs = {"lambda_max": ((), "float64"), "lambda_2": ((), "float64"), "period": ((), "int32")}

    def __call__(self, model, y0):
        y0 = jnp.asarray(y0)
        shape = y0.shape[1:]
        period = jnp.broadcast_to(model.drive_period, shape).astype(y0.dtype)
        exponents, _, ys, y_final = lyapunov_spectrum_core(
            model,
            period,
            y0,
            initial_tangents(2, 2, shape, y0.dtype),
            transient=self.transient,
            periods=self.periods,
            samples=self.n_samples,
            solver=self.solver,
            steps_per_period=self.steps_per_period,
        )
        exponents = -jnp.sort(-jnp.moveaxis(exponents, 0, -1), axis=-1)
        finite = jnp.all(jnp.isfinite(exponents), axis=-1) & jnp.all(jnp.isfinite(y_final), 0)
        exponents = jnp.where(finite[..., None], exponents, jnp.nan)
        theta = jnp.moveaxis(ys[:, 0], 0, -1)
        v = jnp.moveaxis(ys[:, 1], 0, -1)
        found = detect_period(theta, v, max_period=min(MAX_PERIOD, self.n_samples - 1))
        return {
            "lambda_max": exponents[..., 0],
            "lambda_2": exponents[..., 1],
            "period": jnp.where(finite, found, 0).astype(jnp.int32),
        }
