"""`Lyapunov`: the tangent-space Lyapunov spectrum over the pass's window."""

import dataclasses

import jax.numpy as jnp

from ..._core.errors import InputError
from .base import Observable

__all__ = ["Lyapunov"]


@dataclasses.dataclass(frozen=True)
class Lyapunov(Observable):
    """The tangent-space Lyapunov spectrum over the pass's window (Benettin et al. 1980).

    - `spectrum` (k,): exponents in 1/s, sorted descending; `lambda_max` its first, and
      with `second` (False) `lambda_2` its second (where k >= 2).
    `k`: number of exponents (None: the state's dimension, the full spectrum).
    `renormalize_every`: drive periods between Gram-Schmidt steps (1).
    """

    k: int | None = None
    renormalize_every: int = 1
    second: bool = False

    def __post_init__(self):
        if self.k is not None and (isinstance(self.k, bool) or int(self.k) != self.k or self.k < 1):
            raise InputError(f"k must be an integer >= 1 or None, got {self.k!r}")
        value = self.renormalize_every
        if isinstance(value, bool) or int(value) != value or value < 1:
            raise InputError(f"renormalize_every must be an integer >= 1, got {value!r}")

    def tangents(self, kernel):
        n = len(kernel.state_names)
        k = n if self.k is None else int(self.k)
        if k > n:
            raise InputError(f"k must be in [1, {n}] for a {n}-dimensional state, got {k}")
        return k

    def outputs(self, kernel):
        k = self.tangents(kernel)
        spec = {"lambda_max": ((), kernel.dtype), "spectrum": ((k,), kernel.dtype)}
        if self.second and k >= 2:
            spec["lambda_2"] = ((), kernel.dtype)
        return spec

    def compute(self, record, kernel, model):
        dtype = record.log_stretch.dtype
        seconds = (
            record.renormalisations
            * self.renormalize_every
            * jnp.asarray(model.drive_period, dtype)
        )
        exponents = (
            record.log_stretch / jnp.broadcast_to(seconds, record.log_stretch.shape[1:])[None]
        )
        spectrum = -jnp.sort(-jnp.moveaxis(exponents, 0, -1), axis=-1)
        out = {"lambda_max": spectrum[..., 0], "spectrum": spectrum}
        if self.second and spectrum.shape[-1] >= 2:
            out["lambda_2"] = spectrum[..., 1]
        return out
