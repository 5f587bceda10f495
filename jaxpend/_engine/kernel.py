"""The sweep kernel: one integration pass of a chunk, and every observable read from it.

`SweepKernel` is what `run_sweep` calls on each chunk: it casts the chunk to the working
precision, runs `integrate_pass` once with everything the observables need (tangent
vectors for a Lyapunov spectrum, samples for a period), lets each observable compute its
arrays, and sets the per-member status in one place (a member whose state became
non-finite gets status 1 and NaN / 0 outputs; the others are untouched).

Calling the kernel runs the whole pass as one program. For a long chunk the engine runs
it in steps instead, `start`, `advance` over segments of each of the pass's `loops`, and
`finish`, so that it can report progress between segments; the outputs are the same to
the last bit (`_integration/one_pass.py`, "Segments").
"""

import dataclasses

import jax.numpy as jnp
import numpy as np

from .._core.errors import InputError
from .._core.precision import resolve_dtype
from .._core.status import mask_failed, status_of
from .._integration.one_pass import PassCarry, PassPlan
from .._integration.settings import PassSettings, ReadsPassSettings
from ..models import cast_model
from ..models._base import angles_of, state_names_of
from .observables import Lyapunov, Observable
from .settings import default_period_tol

__all__ = ["SweepKernel"]


@dataclasses.dataclass(frozen=True)
class SweepKernel(ReadsPassSettings):
    """`kernel(model, y0) -> {name: (n, *trailing)}` for a chunk of n members.

    - `observables`: a tuple of `Observable`s, computed from one pass.
    - `state_names`, `angles`: the model's layout (`SweepKernel.for_model` reads them).
    - `settings`: the sweep's `SweepSettings` (or a bare `PassSettings`): the transient,
      the window (`periods`) and its last `samples`, the method and the precision.

    What the observables may read besides the record is here too: `samples`,
    `periods`, `precision`, `dtype`, `tol`. Frozen and hashable by value (the settings
    that do not change results take no part), so equal kernels share one compile.
    """

    observables: tuple
    state_names: tuple[str, ...]
    angles: tuple[int, ...]
    settings: PassSettings

    @classmethod
    def for_model(cls, model, observables, settings) -> "SweepKernel":
        return cls(
            observables=tuple(observables),
            state_names=state_names_of(model),
            angles=angles_of(model),
            settings=settings,
        )

    def __post_init__(self):
        if not self.observables or not all(isinstance(o, Observable) for o in self.observables):
            raise InputError("observables must be a non-empty tuple of jaxpend Observables")
        needed = max(o.min_samples() for o in self.observables)
        if self.samples < needed:
            raise InputError(f"samples must be an integer >= {needed}, got {self.samples!r}")
        every = self.renormalize_every
        if self.periods % every:
            raise InputError(
                f"renormalize_every must divide periods, got renormalize_every={every}"
                f" and periods={self.periods}"
            )
        resolve_dtype(self.precision)
        self.tangents  # noqa: B018 (validates k against the state's dimension)

    @property
    def dtype(self):
        return np.dtype(self.precision)

    @property
    def tol(self) -> float:
        """The period tolerance: the sweep's, or the precision's default."""
        tol = getattr(self.settings, "tol", None)
        return default_period_tol(self.precision) if tol is None else tol

    @property
    def tangents(self) -> int:
        return max(o.tangents(self) for o in self.observables)

    @property
    def renormalize_every(self) -> int:
        every = {o.renormalize_every for o in self.observables if isinstance(o, Lyapunov)}
        if len(every) > 1:
            raise InputError(f"observables disagree on renormalize_every: {sorted(every)}")
        return every.pop() if every else 1

    def outputs(self) -> dict:
        """`{name: (trailing shape, dtype)}` of every output, `status` included."""
        spec = {}
        for observable in self.observables:
            for name, (trailing, dtype) in observable.outputs(self).items():
                if name in spec:
                    raise InputError(f"two observables both give {name!r}")
                spec[name] = (tuple(trailing), np.dtype(dtype))
        spec["status"] = ((), np.dtype(np.int32))
        return spec

    def describe(self) -> dict:
        """Everything that determines the results, for the sweep's fingerprint."""
        return {
            "observables": [o.describe() for o in self.observables],
            **self.settings.describe(),
        }

    @property
    def plan(self) -> PassPlan:
        """The pass every chunk runs."""
        return PassPlan(
            self.settings,
            self.angles,
            k=self.tangents,
            renormalize_every=self.renormalize_every,
        )

    @property
    def loops(self) -> tuple[tuple[int, int], ...]:
        """`(periods, cost of one)` of each of the pass's loops (`PassPlan.loops`: one
        without tangents, the transient and the window with them), in steps x
        vector-field evaluations per step (1, +1 per tangent vector) of one member: what
        the engine cuts into segments and weighs its progress by."""
        plan = self.plan
        steps = self.settings.steps_per_period
        costs = (steps,) if not plan.k else (steps, steps * (1 + plan.k))
        return tuple(zip(plan.loops, costs))

    def start(self, model, y0) -> PassCarry:
        """The pass's carry at t = 0 for a chunk (`y0` cast to the working precision)."""
        return self.plan.start(model, jnp.asarray(y0, resolve_dtype(self.precision)))

    def advance(self, loop: int, model, carry: PassCarry, start, stop) -> PassCarry:
        """Periods `start` to `stop` of loop `loop` (an index into `loops`); the bounds
        may be traced, so one program serves every segment."""
        model = cast_model(model, resolve_dtype(self.precision))
        return self.plan.advance(loop, model, carry, start, stop)

    def finish(self, model, carry: PassCarry) -> dict:
        """`{name: (n, *trailing)}`, status included, from the carry after all the loops."""
        model = cast_model(model, resolve_dtype(self.precision))
        record = self.plan.finish(carry)
        out = {}
        for observable in self.observables:
            out.update(observable.compute(record, self, model))
        # The record knows whether state, samples and tangents stayed finite; outputs
        # may be NaN by design (the cycle point of a member without a period).
        status = status_of(record.finite)
        out = mask_failed(out, status)
        out["status"] = status
        return out

    def __call__(self, model, y0) -> dict:
        """The whole pass and the outputs, in one program."""
        carry = self.start(model, y0)
        for loop, (periods, _) in enumerate(self.loops):
            carry = self.advance(loop, model, carry, 0, periods)
        return self.finish(model, carry)
