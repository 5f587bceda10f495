"""How a batch is laid out for XLA's loops, so that a member's bits do not depend on its
batch.

XLA's CPU code for a batch depends on its length. On this 2-core AVX2 machine:

- `simulate`'s constant-step loop rounds a multiply-add alike for every member of a
  batch of 16 or more whose length is a multiple of the vector width. A shorter batch
  (all of its members), and the last few members of one whose length is not such a
  multiple, get other loop code and other last bits: up to ~1e-14 after 30 s of the
  paper's pendulum, which chaos grows. Measured for batches of 1 to 64 members, on one
  device and two.
- The pass (`one_pass.integrate_pass`: `stroboscope`, `tangent_lyapunov`) and the
  two-trajectory estimate round alike for any batch but one of a single member, and so
  does `simulate`'s per-member adaptive path (`diffeqsolve.solve_each`).

So `simulate` pads every device's share to a multiple of `LANES` members and to at least
`FEWEST_PER_DEVICE` (`lane_layout`), and the others pad a lone member to
`FEWEST_MEMBERS`, with copies of the last member whose results are dropped
(`padded_batch`, `pad_members`, `unpadded`). The sweep engine pads its chunks likewise
(`_engine/layout.py`), and the kernel's blocks their tails (`blocks.py`).
tests/test_solve.py, tests/test_section.py and tests/test_lyapunov.py check single
members against their batches.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np

from .._core.defaults import LANES

__all__ = [
    "FEWEST_MEMBERS",
    "FEWEST_PER_DEVICE",
    "lane_layout",
    "pad_members",
    "padded_batch",
    "unpadded",
]

# The fewest members one device's loop may hold (measured on AVX2: 16 and more agree).
FEWEST_PER_DEVICE = 2 * LANES
# The fewest members of a pass or of the per-member adaptive path: a batch of one is the
# degenerate case that XLA compiles to scalar code. Two compile and run about as one
# does; eight cost clearly more (docs/design.md, "How a batch stays ... independent").
FEWEST_MEMBERS = 2


def lane_layout(members: int) -> tuple[int, object]:
    """The padded batch length of the constant-step paths, and the sharding of their
    state (n, padded) over the local devices along the batch (None: one device).

    The batch is split only where every device gets at least `FEWEST_PER_DEVICE`
    members, and never in a process that is one of several (each keeps its own members
    on its own devices); either way a member's bits are those of any other layout.
    """
    devices = jax.local_devices()
    split = len(devices) >= 2 and jax.process_count() == 1
    split = split and members >= FEWEST_PER_DEVICE * len(devices)
    count = len(devices) if split else 1
    per_device = max(FEWEST_PER_DEVICE, -(-members // count))
    padded = count * (-(-per_device // LANES) * LANES)
    if not split:
        return padded, None
    mesh = jax.sharding.Mesh(np.asarray(devices), ("batch",))
    return padded, jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec(None, "batch"))


def padded_batch(model, y0, shape: tuple[int, ...], padded: int):
    """The model's batched parameters and y0 (n, *shape) flattened to one batch axis and
    padded to `padded` members with copies of the last one (whose results are dropped).

    A parameter shared by the batch (0-d) stays shared, so that a term of shared
    parameters only (a fixed drive `A sin(omega t)`) is computed once per stage, as in
    the sweeps (docs/design.md, "Fixed parameters shared by the batch"). That scalar
    arithmetic rounds otherwise than the members' vector code, so a member of `A=1.35`
    and one of `A=[1.35]` may differ in their last bits; each is the same whatever its
    batch mates.
    """
    members = math.prod(shape)

    def pad(leaf):  # (*lead, *shape) -> (*lead, padded)
        return pad_members(leaf.reshape((*leaf.shape[: leaf.ndim - len(shape)], members)), padded)

    model = jax.tree_util.tree_map(
        lambda leaf: pad(jnp.broadcast_to(leaf, shape)) if jnp.ndim(leaf) else leaf, model
    )
    return model, pad(y0)


def pad_members(flat, padded: int):
    """`flat` (..., members) padded to (..., padded) with copies of its last member."""
    if padded == flat.shape[-1]:
        return flat
    copies = jnp.repeat(flat[..., -1:], padded - flat.shape[-1], axis=-1)
    return jnp.concatenate([flat, copies], axis=-1)


def unpadded(array, shape: tuple[int, ...]):
    """An output of a padded batch, (..., padded), as the batch's own (..., *shape)."""
    return array[..., : math.prod(shape)].reshape((*array.shape[:-1], *shape))
