"""Lyapunov spectra in tangent space (Benettin et al. 1980).

## Description

Next to the state y, k tangent vectors w_1..w_k follow the variational equation

    dy/dt = f(t, y),    dw_i/dt = J(t, y) w_i,    J = df/dy,

where J w is computed by forward-mode differentiation (`jax.jvp`) of the model's own
vector field: no Jacobian is written by hand, so any model works. State and tangents are
one pytree `(y, W)` stepped together by the integration pass every sweep uses
(`_pass.py`, `_tangent.py`), so members of a batch stay independent, omega may differ
from member to member, and a sweep gets the spectrum from the same integration as its
samples (the `Lyapunov` observable).

Every `renormalize_every` drive periods (default 1) the tangent vectors are
re-orthonormalised by modified Gram-Schmidt, W = Q R; the stretch factors R_ii are the
growth of the i-th volume direction, and after n renormalisations over the time t_n

    lambda_i = (1 / t_n) sum_j log R_ii^(j)            (Benettin et al. 1980, eq. 12)

which is ChaosTools.jl's `lyapunovspectrum`. sum_i lambda_i is the mean of the trace of J
(Liouville); for the damped pendulum trace J = -beta, so lambda_1 + lambda_2 = -beta
exactly, up to the integration and Gram-Schmidt rounding: a check used by the tests.
Gram-Schmidt itself is in `_gram_schmidt.py`.

## Performance notes

The k tangent pushes are `jax.vmap` of `jax.jvp` over the k vectors with the state
unbatched, so the vector field's primal is evaluated once per stage: the cost of a step
is about (1 + k) field evaluations. Gram-Schmidt is written in `jnp` over the batch
(not `jnp.linalg.qr`, which on CPU runs one LAPACK call per member).

Benettin, G., Galgani, L., Giorgilli, A., Strelcyn, J.-M. (1980). Lyapunov characteristic
exponents for smooth dynamical systems and for Hamiltonian systems; a method for computing
all of them. Meccanica 15, 9-20 and 21-30.
"""

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from .._core.defaults import DEFAULT_STEPS_PER_PERIOD
from .._core.errors import InputError
from .._core.memory import check_fits_in_memory
from .._core.precision import resolve_dtype
from .._core.status import mask_failed, status_of
from .._integration.one_pass import integrate_pass
from .._integration.simulate import batched_initial_state
from .._integration.stepping import DEFAULT_SOLVER
from ..models import cast_model

__all__ = ["LyapunovSpectrum", "tangent_lyapunov"]


class LyapunovSpectrum(eqx.Module):
    """The result of `tangent_lyapunov`.

    - `exponents`: (*batch, k), in 1/s, sorted descending (lambda_1 >= lambda_2 ...).
    - `history`: (*batch, periods, k) running estimates after each drive period, in
      Gram-Schmidt order (which is descending once converged), or None unless
      `history=True`. Entries before the first renormalisation are NaN.
    - `ys`: (*batch, samples, n) stroboscopic states of the last `samples` periods (the
      same integration; for `detect_period`), angles wrapped; `theta`, `v` its
      components for a 2-component state.
    - `status`: (*batch) per-member status (see `jaxpend.STATUS_NAMES`); a failed member
      has NaN exponents.
    - `precision`: "float64" or "float32"; `provenance`: the settings, as (name, value)
      pairs (transient, periods, renormalize_every, steps_per_period, solver).
    """

    exponents: Float[Array, "*batch k"]
    history: Float[Array, "*batch periods k"] | None
    ys: Float[Array, "*batch samples n"]
    status: Int[Array, "*batch"]
    precision: str = eqx.field(static=True)
    provenance: tuple = eqx.field(static=True, default=())

    def arrays(self, model=None, *, axes=None) -> dict:
        """The spectrum as numpy arrays, with the description of their Dataset: the
        `exponents` over (*batch, `exponent`), `history` over (*batch, `period`,
        `exponent`), the samples `ys` over (*batch, `sample`, `component`), `status`.
        `model` and `axes` name the batch's axes as in `Simulation.to_xarray`."""
        from .._core.labelled import attach, describe, field_attrs, variable
        from .._core.status import STATUS_ATTRS
        from .._integration.labels import batch_axes

        status = np.asarray(self.status)
        batch = batch_axes(status.shape, model=model, axes=axes)
        dims, shape = list(batch.dims), batch.shape
        exponents = np.asarray(self.exponents)
        arrays = {
            "exponents": exponents.reshape((*shape, exponents.shape[-1])),
            "status": status.reshape(shape),
            **batch.arrays(),
        }
        rate = {"units": "1/s"}
        variables = {
            "exponents": variable(
                [*dims, "exponent"], {"long_name": "Lyapunov spectrum, descending", **rate}
            ),
            "status": variable(dims, STATUS_ATTRS),
        }
        coords = batch.labels()
        if self.history is not None:
            history = np.asarray(self.history)
            arrays["history"] = history.reshape((*shape, *history.shape[-2:]))
            variables["history"] = variable(
                [*dims, "period", "exponent"],
                {"long_name": "running estimate after each drive period", **rate},
            )
        ys = np.asarray(self.ys)
        if ys.shape[-2]:
            names = tuple(getattr(model, "state_names", ()) or ()) if model is not None else ()
            names = (
                names
                if len(names) == ys.shape[-1]
                else tuple(f"y{i + 1}" for i in range(ys.shape[-1]))
            )
            units = dict(getattr(model, "units", {}) or {}) if model is not None else {}
            arrays["ys"] = ys.reshape((*shape, *ys.shape[-2:]))
            variables["ys"] = variable(
                [*dims, "sample", "component"], {"long_name": "stroboscopic states"}
            )
            coords["component"] = variable(
                ["component"],
                {"units": [field_attrs(units, n)["units"] for n in names]},
                values=list(names),
            )
        attrs = {
            "model": type(model).__name__ if model is not None else None,
            "precision": self.precision,
            **batch.fixed,
            **dict(self.provenance),
        }
        return attach(
            arrays,
            describe(result="LyapunovSpectrum", variables=variables, coords=coords, attrs=attrs),
        )

    def to_xarray(self, model=None, *, axes=None):
        """The spectrum as an `xarray.Dataset` (see `arrays`).

        **Raises:** `MissingExtraError` without the extra `jaxpend[xarray]`.
        """
        from .._core.labelled import to_dataset

        return to_dataset(self.arrays(model, axes=axes))

    @property
    def lambda_max(self) -> Float[Array, "*batch"]:
        return self.exponents[..., 0]

    @property
    def theta(self) -> Float[Array, "*batch samples"]:
        return self.ys[..., 0]

    @property
    def v(self) -> Float[Array, "*batch samples"]:
        return self.ys[..., 1]


def tangent_lyapunov(
    model: eqx.Module,
    y0=None,
    *,
    periods: int = 2000,
    transient: int = 200,
    k: int | None = None,
    renormalize_every: int = 1,
    samples: int = 0,
    history: bool = False,
    solver=DEFAULT_SOLVER,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    precision: str = "float64",
) -> LyapunovSpectrum:
    """Lyapunov spectrum of a driven model in tangent space, for every batch member.

    **Arguments:**

    - `model`: a driven model with a `drive_period` (any `DrivenModel`); array
      parameters make a batch (omega may differ per member).
    - `y0`: initial state at t = 0, a tuple of components or an array (n, *batch);
      default the model's `initial_state`.
    - `periods`: drive periods over which the exponents are averaged (default 2000).
    - `transient`: drive periods of the state alone, discarded first (default 200).
    - `k`: number of exponents, 1..n (default None: n, the full spectrum).
    - `renormalize_every`: drive periods between Gram-Schmidt steps (default 1); it must
      divide `periods`.
    - `samples`: stroboscopic states kept from the last periods, for `detect_period`
      (default 0).
    - `history`: also return the running estimate after every period (default False;
      memory batch x periods x k, counted before any work).
    - `solver`, `steps_per_period`: fixed-step method (default Dopri8, 32 steps).
    - `precision`: "float64" (default) or "float32".

    **Returns:** a `LyapunovSpectrum`; exponents in 1/s (time in seconds, not periods).

    **Raises:** `ValueError` for counts out of range, or before any work for a result
    that would not fit in memory. A member whose state or tangents become non-finite
    gets NaN and `STATUS_NONFINITE` (the batch carries on). Memory does not grow with
    `periods` unless `history=True`.
    """
    _check(
        periods=periods,
        transient=transient,
        renormalize_every=renormalize_every,
        samples=samples,
        steps_per_period=steps_per_period,
    )
    dtype = resolve_dtype(precision)
    model = cast_model(model, dtype)
    y0, shape = batched_initial_state(model, y0, dtype)
    n = y0.shape[0]
    k = n if k is None else k
    if isinstance(k, bool) or int(k) != k or not 1 <= k <= n:
        raise InputError(f"k must be an integer in [1, {n}] for a {n}-D model, got {k!r}")
    if periods % renormalize_every:
        raise InputError(
            f"renormalize_every must divide periods, got renormalize_every={renormalize_every}"
            f" and periods={periods}"
        )
    if samples > periods:
        raise InputError(f"samples must be <= periods = {periods}, got {samples}")
    members, itemsize = math.prod(shape), np.dtype(dtype).itemsize
    kept = samples * n + (periods * k if history else 0)
    check_fits_in_memory(
        members * kept * itemsize,
        f"{members} members x ({samples} samples x {n}"
        + (f" + {periods} periods of history x {k}" if history else "")
        + f") x {itemsize} B",
        advice="use fewer members, fewer samples or no history",
    )
    exponents, estimates, ys, status = _tangent_lyapunov(
        model,
        y0,
        int(k),
        transient,
        periods,
        renormalize_every,
        samples,
        history,
        solver,
        steps_per_period,
    )
    provenance = (
        ("transient", int(transient)),
        ("periods", int(periods)),
        ("renormalize_every", int(renormalize_every)),
        ("steps_per_period", int(steps_per_period)),
        ("solver", "Dopri8" if solver is DEFAULT_SOLVER else type(solver).__name__),
    )
    return LyapunovSpectrum(
        exponents=exponents,
        history=estimates,
        ys=ys,
        status=status,
        precision=precision,
        provenance=provenance,
    )


@eqx.filter_jit
def _tangent_lyapunov(
    model, y0, k, transient, periods, renormalize_every, samples, history, solver, steps_per_period
):
    record = integrate_pass(
        model,
        y0,
        transient=transient,
        periods=periods,
        samples=samples,
        k=k,
        renormalize_every=renormalize_every,
        history=history,
        solver=solver,
        steps_per_period=steps_per_period,
    )
    dtype = y0.dtype
    period = jnp.broadcast_to(jnp.asarray(model.drive_period, dtype), y0.shape[1:])
    interval = renormalize_every * period
    exponents = record.log_stretch / (record.renormalisations * interval)[None]
    out = {"exponents": -jnp.sort(-jnp.moveaxis(exponents, 0, -1), axis=-1)}
    out["ys"] = jnp.moveaxis(record.samples, (0, 1), (-2, -1))
    if history:
        done = jnp.arange(1, periods + 1)
        count = (done // renormalize_every).astype(dtype)
        count = count.reshape((periods,) + (1,) * (record.history.ndim - 1))
        estimates = jnp.where(count > 0, record.history / (count * interval[None, None]), jnp.nan)
        out["history"] = jnp.moveaxis(estimates, (0, 1), (-2, -1))  # (*batch, periods, k)
    status = status_of(record.finite)
    out = mask_failed(out, status)
    return out["exponents"], out.get("history"), out["ys"], status


def _check(**counts):
    minimum = {"transient": 0, "samples": 0}
    for name, value in counts.items():
        low = minimum.get(name, 1)
        if isinstance(value, bool) or int(value) != value or value < low:
            raise InputError(f"{name} must be an integer >= {low}, got {value!r}")
