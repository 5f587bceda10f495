"""One integration pass: the loop over drive periods that every observable reads.

A pass integrates `transient` drive periods of the state alone, then a window of
`periods` drive periods (the last one only when tangents need it) in which it records
what observables need:

- the stroboscopic states at the start of the window's last `samples` periods
  (t = (transient + periods - samples + i) T), angles wrapped to [-pi, pi), and the
  whole turns removed from the first angle between consecutive samples;
- with `k > 0`, k tangent vectors stepped with the state (`Tangent`), re-orthonormalised
  every `renormalize_every` periods (Gram-Schmidt), and the running sum of the logs of
  their stretches (Benettin et al. 1980; see `_lyapunov.py`);
- optionally (`history=True`) the running Lyapunov estimate after every period.

Memory is the same whatever the number of periods: the loops carry the state, the
tangents and fixed-size buffers (samples, and the history only when it is asked for,
which the caller counts in its memory check), never a series as long as the run.

**Loops.** Without tangents the transient and the window are one loop over all the
pass's periods, whose body records a period only from the first sample on (earlier
periods write slot 0 of the buffers, which the first recorded period overwrites): the
Runge-Kutta step, most of the program, is then compiled once instead of twice, and the
state's arithmetic is the same in every period either way. With tangents the transient
advances the state alone and the window the state and its tangents: two loops, two
bodies.

**Segments.** The pass is its steps, `PassPlan.start`, `advance` over each of its
`loops`, and `finish`, with the loops' carry (`PassCarry`) handed from one to the next.
`integrate_pass` runs them in one program; the sweep engine may instead run each loop
as several segments `[start, stop)` of periods, one program each, with the carry left
on the device, to report progress within a long chunk (`_engine/executor.py`). The
results are the same to the last bit: a segment runs the same loop body, whose
arithmetic reads the period index only to place samples and renormalisations
(`advance_one_period` ignores it), so where a loop is cut changes nothing.

Angles are wrapped once per period, which changes nothing in the dynamics (a model's
field is 2 pi-periodic in its angles, see `DrivenModel`) and keeps them where floats are
dense: a rotating orbit winds 2 pi per period, and after 300 periods an unwrapped
float32 angle (~2000 rad) would carry only 1e-4 rad of resolution.
"""

import dataclasses
import math

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float, Int

from .._numerics.gram_schmidt import gram_schmidt, initial_tangents
from .._numerics.runge_kutta import VectorFieldTerm
from ..models._base import angles_of
from .blocks import FLAT, AutoSchedule, BlockSchedule, advance_in_blocks
from .lanes import FEWEST_MEMBERS, padded_batch, unpadded
from .settings import PassSettings, ReadsPassSettings
from .stepping import PhaseTime, advance_one_period
from .tangent import Tangent

__all__ = ["PassCarry", "PassPlan", "PassRecord", "integrate_pass", "wrap_angle", "wrap_angles"]


def wrap_angle(theta: Float[Array, "..."]) -> Float[Array, "..."]:
    """theta mapped to [-pi, pi)."""
    return jnp.mod(theta + jnp.pi, 2 * jnp.pi) - jnp.pi


def wrap_angles(y: Float[Array, "n *batch"], angles: tuple[int, ...]):  # noqa: F821
    """Wrap the components `angles` of y; return (y, whole turns removed from the first)."""
    if not angles:
        return y, jnp.zeros(y.shape[1:], jnp.int32)
    turns = None
    for index in angles:
        wrapped = wrap_angle(y[index])
        if turns is None:
            turns = jnp.round((y[index] - wrapped) / (2 * jnp.pi)).astype(jnp.int32)
        y = y.at[index].set(wrapped)
    return y, turns


class PassRecord(eqx.Module):
    """What one pass recorded, batch axes last as the integration holds them.

    - `samples`: (samples, n, *batch) stroboscopic states, angles wrapped.
    - `turns`: (samples - 1, *batch) whole turns of the first angle between samples
      (zeros for a model without angles).
    - `log_stretch`: (k, *batch) sums of log R_ii over the renormalisations, or None.
    - `renormalisations`: how many renormalisations the sums hold (a Python int).
    - `history`: (periods, k, *batch) running sums after each period, or None.
    - `finite`: (*batch) whether the state (and tangents) stayed finite.
    """

    samples: Float[Array, "samples n *batch"]
    turns: Int[Array, "samples_minus_1 *batch"]  # noqa: F821 (jaxtyping shape)
    log_stretch: Float[Array, "k *batch"] | None  # noqa: F821
    history: Float[Array, "periods k *batch"] | None  # noqa: F821
    finite: Bool[Array, "*batch"]
    renormalisations: int = eqx.field(static=True)


class PassCarry(eqx.Module):
    """The loops' state between the steps of a pass, batch axes last in every array.

    - `y`: (n, *batch) the state, angles wrapped.
    - `tangents`: (k, n, *batch) or None; `log_stretch`: (k, *batch) or None.
    - `buffers`: `samples` (ring, n, *batch), `turns` (ring, *batch) and, with history,
      `history` (periods, k, *batch).
    """

    y: Float[Array, "n *batch"]  # noqa: F821 (jaxtyping shape)
    tangents: Float[Array, "k n *batch"] | None  # noqa: F821 (jaxtyping shape)
    log_stretch: Float[Array, "k *batch"] | None  # noqa: F821
    buffers: dict


def _period_terms(model, y, k):
    dtype = y.dtype
    period = jnp.broadcast_to(jnp.asarray(model.drive_period, dtype), y.shape[1:])
    state_term = VectorFieldTerm(PhaseTime(model, period))
    tangent_term = VectorFieldTerm(PhaseTime(Tangent(model), period)) if k else None
    return state_term, tangent_term


@dataclasses.dataclass(frozen=True)
class PassPlan(ReadsPassSettings):
    """One pass: its `settings` (`PassSettings`: transient, window, samples, method),
    what the model and the observables add to them, and its steps (module
    docstring).

    - `angles`: the state components that are angles (wrapped once per period).
    - `k`: tangent vectors carried (0: none); `renormalize_every`: periods between
      their Gram-Schmidt steps; `history`: keep the running estimate every period.

    Frozen and hashable, so that it can be a static argument of a jitted step.
    """

    settings: PassSettings
    angles: tuple[int, ...]
    k: int = 0
    renormalize_every: int = 1
    history: bool = False
    # How the loops walk the batch (`blocks.py`): by default the schedule that
    # `schedule_for` picks for the batch, the backend and every local device, as the
    # sweep engine shards a chunk; the arithmetic of each member is the same either way.
    schedule: BlockSchedule | AutoSchedule = AutoSchedule()

    @property
    def window_loop(self) -> int:
        """Periods the window's loop runs: `periods`, or `periods - 1` without tangents
        (the last period would only carry the state past the last sample)."""
        return self.periods if self.k else self.periods - 1

    @property
    def loops(self) -> tuple[int, ...]:
        """Periods of each of the pass's loops, in the order they run (module
        docstring, "Loops"): without tangents one loop, the transient and the window's
        loop together; with tangents the transient, then the window."""
        if self.k:
            return (self.transient, self.window_loop)
        return (self.transient + self.window_loop,)

    @property
    def ring(self) -> int:
        return max(self.samples, 1)

    def start(self, model, y0: Float[Array, "n *batch"]) -> PassCarry:  # noqa: F821
        """The carry at t = 0: `y0` (in the working precision) wrapped, empty buffers."""
        dtype = y0.dtype
        shape = y0.shape[1:]
        y = wrap_angles(y0, self.angles)[0]
        buffers = {
            "samples": jnp.zeros((self.ring, *y.shape), dtype),
            "turns": jnp.zeros((self.ring, *shape), jnp.int32),
        }
        tangents = log_stretch = None
        if self.k:
            tangents = initial_tangents(y.shape[0], self.k, shape, dtype)
            log_stretch = jnp.zeros((self.k, *shape), dtype)
            if self.history:
                buffers["history"] = jnp.zeros((self.periods, self.k, *shape), dtype)
        return PassCarry(y=y, tangents=tangents, log_stretch=log_stretch, buffers=buffers)

    def block_schedule(self, carry: PassCarry) -> BlockSchedule:
        """The schedule of the loops for this carry's batch (`schedule`, resolved)."""
        if not isinstance(self.schedule, AutoSchedule):
            return self.schedule
        if carry.y.ndim != 2:  # a batch of several axes stays whole
            return FLAT
        n, members = carry.y.shape
        return self.schedule.resolve(members, n * (1 + self.k))

    def advance(self, loop: int, model, carry: PassCarry, start, stop) -> PassCarry:
        """Periods `start` to `stop` (0 <= start <= stop <= loops[loop]) of loop `loop`,
        recording samples, turns, stretches and history where the window is. The
        bounds may be traced: one compiled segment serves them all."""
        schedule = self.block_schedule(carry)
        if not self.k:
            # One loop, recording from the pass's first sample on.
            first_sample = self.transient + self.periods - self.samples
            return advance_in_blocks(
                self._advance_recording, schedule, model, carry, start, stop, first_sample
            )
        if loop == 0:
            return advance_in_blocks(self._advance_transient, schedule, model, carry, start, stop)
        # The loop over periods outside and the blocks inside it, so that Gram-Schmidt
        # runs over the whole batch, as before: XLA emits its sums over the state's
        # components with other roundings for other batch sizes (1024 members round
        # otherwise than 4096), so a block of its own would change the exponents' last
        # bits. The 8 or 32 steps of a period are what the blocks keep in cache.
        first_sample = self.periods - self.samples
        return self._advance_recording(model, carry, start, stop, first_sample, schedule)

    def _advance_transient(self, model, carry: PassCarry, start, stop) -> PassCarry:
        state_term, _ = _period_terms(model, carry.y, 0)

        def advance_state(j, y):
            y = advance_one_period(
                state_term, self.settings.stepper, self.settings.steps_per_period, y, j
            )
            return wrap_angles(y, self.angles)[0]

        y = jax.lax.fori_loop(start, stop, advance_state, carry.y)
        return PassCarry(
            y=y, tangents=carry.tangents, log_stretch=carry.log_stretch, buffers=carry.buffers
        )

    def _advance_recording(
        self, model, carry: PassCarry, start, stop, first_sample, schedule=FLAT
    ) -> PassCarry:
        # Periods are counted from the loop's own start (the window's, with tangents; the
        # pass's, without), `first_sample` the first one recorded; `schedule`: the blocks
        # of each period's steps with tangents (`advance`).
        k, ring, angles = self.k, self.ring, self.angles
        renormalize_every, history = self.renormalize_every, self.history
        solver, steps_per_period = self.settings.stepper, self.settings.steps_per_period
        state_term, _ = _period_terms(model, carry.y, 0)

        def advance_with_tangents(model, state, j):
            _, tangent_term = _period_terms(model, state[0], k)
            return advance_one_period(tangent_term, solver, steps_per_period, state, j)

        def one_period(j, carry):
            y, tangents, log_stretch, buffers = carry
            # Periods before the recorded ones write slot 0, which the first recorded
            # period overwrites: one loop body for the whole loop, compiled once.
            slot = jnp.clip(j - first_sample, 0, ring - 1)
            buffers = dict(buffers)
            buffers["samples"] = jax.lax.dynamic_update_index_in_dim(buffers["samples"], y, slot, 0)
            # With tangents the period index is the window's own, j, not transient + j:
            # by periodicity no step reads it, and this keeps the transient out of the
            # traced program, so windows that differ only in their transient share one
            # compiled segment (a persistent-cache hit).
            if k:
                y, tangents = advance_in_blocks(
                    advance_with_tangents, schedule, model, (y, tangents), j
                )
                done = j + 1
                orthonormal, stretch = gram_schmidt(tangents)
                if renormalize_every == 1:
                    tangents, log_stretch = orthonormal, log_stretch + jnp.log(stretch)
                else:
                    now = done % renormalize_every == 0
                    tangents = jnp.where(now, orthonormal, tangents)
                    log_stretch = jnp.where(now, log_stretch + jnp.log(stretch), log_stretch)
                if history:
                    buffers["history"] = jax.lax.dynamic_update_index_in_dim(
                        buffers["history"], log_stretch, j, 0
                    )
            else:
                y = advance_one_period(state_term, solver, steps_per_period, y, j)
            y, turns = wrap_angles(y, angles)
            buffers["turns"] = jax.lax.dynamic_update_index_in_dim(buffers["turns"], turns, slot, 0)
            return y, tangents, log_stretch, buffers

        loop_carry = (carry.y, carry.tangents, carry.log_stretch, carry.buffers)
        y, tangents, log_stretch, buffers = jax.lax.fori_loop(start, stop, one_period, loop_carry)
        return PassCarry(y=y, tangents=tangents, log_stretch=log_stretch, buffers=buffers)

    def finish(self, carry: PassCarry) -> PassRecord:
        """The record, from the carry after the whole window."""
        samples, ring = self.samples, self.ring
        y, buffers = carry.y, dict(carry.buffers)
        if not self.k:
            # The window's loop stopped at the last sample (`window_loop`): record it.
            buffers["samples"] = jax.lax.dynamic_update_index_in_dim(
                buffers["samples"], y, ring - 1, 0
            )
        finite = jnp.all(jnp.isfinite(y), axis=0) & jnp.all(
            jnp.isfinite(buffers["samples"]), axis=(0, 1)
        )
        if self.k:
            finite &= jnp.all(jnp.isfinite(carry.log_stretch), axis=0)
        return PassRecord(
            samples=buffers["samples"][:samples],
            turns=buffers["turns"][: max(samples - 1, 0)],
            log_stretch=carry.log_stretch,
            history=buffers.get("history"),
            finite=finite,
            renormalisations=self.periods // self.renormalize_every,
        )


def integrate_pass(
    model,
    y0: Float[Array, "n *batch"],  # noqa: F821 (jaxtyping shape)
    *,
    angles: tuple[int, ...] | None = None,
    transient: int,
    periods: int,
    samples: int | None = None,
    k: int = 0,
    renormalize_every: int = 1,
    history: bool = False,
    solver,
    steps_per_period: int,
    schedule: BlockSchedule | AutoSchedule = AutoSchedule(devices=1),
) -> PassRecord:
    """The jit-able pass (see the module docstring); all counts and flags are static.

    `model` is a driven vector field with a `drive_period` (per member); `y0` the state at
    t = 0, already in the working precision; `angles` its angle components (default the
    model's own, `angles_of`); `samples <= periods` (default `periods`: a sample every
    period of the window); `renormalize_every` divides `periods`. The steps of
    `PassPlan` in one program, each loop whole.
    `schedule` (`blocks.py`) is how the loops walk the batch: by default the one
    `schedule_for` picks for a batch on one device; it changes no result.

    The batch runs flattened to one axis, and a lone member with a copy of itself
    (dropped): a batch of one member compiles to other (scalar) code, which rounds
    otherwise (`blocks.py`, "Same bits"), so a member's bits would depend on whether it
    came alone.
    """
    shape = y0.shape[1:]
    model, y0 = padded_batch(model, y0, shape, max(math.prod(shape), FEWEST_MEMBERS))
    angles = angles_of(model) if angles is None else angles
    samples = periods if samples is None else samples
    settings = PassSettings(
        transient=transient,
        periods=periods,
        samples=samples,
        steps_per_period=steps_per_period,
        precision=str(y0.dtype),
        solver=solver,
    )
    plan = PassPlan(
        settings,
        tuple(angles),
        k=k,
        renormalize_every=renormalize_every,
        history=history,
        schedule=schedule,
    )
    carry = plan.start(model, y0)
    for loop, periods in enumerate(plan.loops):
        carry = plan.advance(loop, model, carry, 0, periods)
    return jax.tree_util.tree_map(lambda array: unpadded(array, shape), plan.finish(carry))
