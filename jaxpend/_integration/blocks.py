"""The kernel's schedule: the batch in blocks of members, the period loop inside each.

A pass (`one_pass.py`) advances every member through the same periods with the same
steps. Written over the whole batch, each Runge-Kutta stage is one XLA loop over all
members that writes its increments, which the later stages read back: 13 stage arrays
of the whole batch per Dopri8 step, 21 MB at 10^5 members, far out of a core's cache.
Walked in blocks instead (the loop over blocks outside, the loop over periods inside), a
block's stages stay in L1/L2 for all its periods.

**How XLA's CPU runtime runs the loops** decides the block size (benchmarks/README.md,
"the kernel's schedule", has the timings):

- By default every stage is a kernel of its own, dispatched by XLA's thunk runtime, and
  XLA splits any kernel its cost model finds costly (10 cycles per byte touched, 100 us
  per task) over the intra-op thread pool. A Dopri8 stage of more than ~90 pendulum
  members qualifies, although it takes ~2 us, so the split costs a thread hand-off per
  stage; with one host device per core the devices' tasks also fight for the same
  threads. Blocks of 256 then ran at a third of the flat pass's speed. Below the
  threshold nothing is split and each device's program keeps to its own thread: the
  blocks hold `_THUNK_BLOCK_MEMBERS` (64) members.
- With XLA's option `xla_cpu_small_while_loop_byte_threshold` raised
  (`HOISTED_LOOPS_FLAG`, which the CLI sets with JAXPEND_HOISTED_LOOPS=1), a loop is compiled
  into one kernel, on one thread, with no dispatch between the stages: 1.25x the speed
  per core of the default, at any block size. The blocks are then sized for the cache
  (`_HOISTED_BLOCK_VALUES`, 256 pendulum members: 53 kB of stages).

A single device on several cores keeps the flat pass (XLA's split of its large loops is
what uses the cores), and so do GPUs: one kernel per stage over the whole batch is what
fills them.

**Groups.** The sweep engine shards a chunk along the batch over the local devices.
The blocks are cut within each device's share: the batch (..., N) is seen as
(..., groups, N / groups), and block i is the members [i B, (i + 1) B) of every group,
so each device advances its own block, XLA's partitioner keeps every slice local (no
communication), and the pass is the same program on one device or on several.

**Same bits.** Members are independent and every member's arithmetic is the same
sequence of operations whatever its block; XLA's vector and scalar loops round alike
here, and so do the hoisted and the dispatched kernels (tests/test_kernel_schedule.py).
The one program that rounds differently is a batch of a single member, so a block never
has one: a share that does not fill its blocks is padded with copies of its last member,
whose results are dropped.
"""

import dataclasses
import os

import jax
import jax.numpy as jnp

from .._core.errors import InputError
from .._core.xla_flags import HOISTED_LOOPS_FLAG, loops_hoisted
from .lanes import pad_members

__all__ = [
    "AutoSchedule",
    "BlockSchedule",
    "FLAT",
    "HOISTED_LOOPS_FLAG",
    "advance_in_blocks",
    "loops_hoisted",
    "schedule_for",
]

# Members per block when XLA dispatches every stage (its default): few enough that its
# CPU cost model splits no stage over threads (the largest Dopri8 stage of the pendulum
# is split from 96 members, with two tangent vectors from ~100; 64 is split in neither).
_THUNK_BLOCK_MEMBERS = 64
# Values of the state (members x components, tangents included) one stage of a block
# writes when XLA compiles a whole loop into one kernel (`HOISTED_LOOPS_FLAG`): sized for
# the cache, 13 stages x 512 values x 8 bytes = 53 kB (256 pendulum members, 80 with two
# tangent vectors).
_HOISTED_BLOCK_VALUES = 512
# Blocks are a multiple of the float64 lanes of an AVX-512 register.
_LANES = 8


@dataclasses.dataclass(frozen=True)
class BlockSchedule:
    """How a pass walks its batch (module docstring).

    - `block`: members per block in each group; None for the whole batch at once (the
      flat pass).
    - `groups`: equal parts of the batch advanced side by side, one per device the batch
      is sharded over (1: one device).
    """

    block: int | None = None
    groups: int = 1

    def __post_init__(self):
        if self.block is not None and (self.block < _LANES or self.block % _LANES):
            raise InputError(
                f"block must be None or a multiple of {_LANES} members, got {self.block!r}"
            )
        if self.groups < 1:
            raise InputError(f"groups must be >= 1, got {self.groups!r}")


FLAT = BlockSchedule()


@dataclasses.dataclass(frozen=True)
class AutoSchedule:
    """The schedule `schedule_for` picks when the pass is traced, for the batch, the
    backend and `devices`, the devices the batch is sharded over (None: every local
    device, as the sweep engine shards a chunk)."""

    devices: int | None = None

    def resolve(self, members: int, components: int) -> BlockSchedule:
        devices = jax.local_device_count() if self.devices is None else self.devices
        return schedule_for(jax.default_backend(), members, components=components, devices=devices)


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def schedule_for(
    backend: str,
    members: int,
    *,
    components: int,
    devices: int = 1,
    cores: int | None = None,
    hoisted: bool | None = None,
) -> BlockSchedule:
    """The schedule of a pass of `members` (the whole batch, over all its devices).

    **Arguments:**

    - `backend`: `jax.default_backend()` of the pass ("cpu", "gpu", "tpu").
    - `members`: the batch size.
    - `components`: state values per member that a stage writes, n (1 + k) for a state
      of n components and k tangent vectors.
    - `devices`: devices the batch is sharded over; `cores`: CPU cores (default: those
      this process may run on); `hoisted`: whether XLA compiles loops into single
      kernels (default: `loops_hoisted()`).

    **Returns:** on a CPU with at most one core per device, blocks per device of
    `_HOISTED_BLOCK_VALUES / components` members (a multiple of 8) with hoisted loops
    and of `_THUNK_BLOCK_MEMBERS` without; the flat pass otherwise (a GPU, one device on
    several cores, or at most one block per device).
    """
    cores = _cores() if cores is None else cores
    if backend != "cpu" or cores >= 2 * devices or members % devices:
        return FLAT
    hoisted = loops_hoisted() if hoisted is None else hoisted
    if hoisted:
        block = max(_LANES, _HOISTED_BLOCK_VALUES // max(1, components) // _LANES * _LANES)
    else:
        block = _THUNK_BLOCK_MEMBERS
    if members // devices <= block:
        return FLAT
    return BlockSchedule(block=block, groups=devices)


def advance_in_blocks(advance, schedule: BlockSchedule, model, carry, *args):
    """`advance(model, carry, *args) -> carry`, run block after block.

    `carry` is a pytree whose every leaf has the batch, 1-D, as its last axis; each leaf
    of `model` either has it too (a parameter per member) or broadcasts (0-d, or a last
    axis of 1) and is handed whole to every block. Falls back to one call over the whole
    batch for the flat schedule, a batch of another shape, or one block's worth.
    """
    leaves = jax.tree_util.tree_leaves(carry)
    batch = leaves[0].shape[-1] if leaves and leaves[0].ndim else None
    block, groups = schedule.block, schedule.groups
    if (
        block is None
        or batch is None
        or batch % groups
        or batch // groups <= block
        or any(leaf.ndim == 0 or leaf.shape[-1] != batch for leaf in leaves)
        or any(
            jnp.ndim(p) and jnp.shape(p)[-1] not in (1, batch)
            for p in jax.tree_util.tree_leaves(model)
        )
    ):
        return advance(model, carry, *args)
    share = batch // groups
    n_blocks = -(-share // block)
    padded = n_blocks * block

    def split(leaf):
        # (..., batch) -> (..., groups, padded): each group's share, its tail padded with
        # copies of its last member.
        return pad_members(leaf.reshape(*leaf.shape[:-1], groups, share), padded)

    def join(leaf):
        return leaf[..., :share].reshape(*leaf.shape[:-2], batch)

    def per_member(leaf):
        return jnp.ndim(leaf) > 0 and jnp.shape(leaf)[-1] == batch

    blocked_model = jax.tree_util.tree_map(
        lambda p: split(jnp.asarray(p)) if per_member(p) else p, model
    )

    def take(tree, i):
        return jax.tree_util.tree_map(
            lambda leaf: jax.lax.dynamic_slice_in_dim(leaf, i * block, block, axis=-1), tree
        )

    def one_block(i, blocked_carry):
        model_i = jax.tree_util.tree_map(
            lambda p, q: (
                jax.lax.dynamic_slice_in_dim(q, i * block, block, axis=-1) if per_member(p) else p
            ),
            model,
            blocked_model,
        )
        advanced = advance(model_i, take(blocked_carry, i), *args)
        return jax.tree_util.tree_map(
            lambda whole, part: jax.lax.dynamic_update_slice_in_dim(
                whole, part, i * block, axis=-1
            ),
            blocked_carry,
            advanced,
        )

    blocked_carry = jax.lax.fori_loop(0, n_blocks, one_block, jax.tree_util.tree_map(split, carry))
    return jax.tree_util.tree_map(join, blocked_carry)
