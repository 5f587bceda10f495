"""The device's side of the queue's batch: its slots in chunks of one size.

Each batch size the queue uses (the pilot, the full batch, a tail) would be a compile
of its own of the segment and of the refill, a few seconds each on a CPU: more than a
small search integrates. So the slots live in chunks of one fixed size, `chunk`
(`chunk_size`: the pilot's size for a large batch), and a batch of `size` slots is
ceil(size / chunk) chunks, the last one padded with inactive slots: one compiled
program of each kind serves every batch size of a run, and a segment of the batch is
one call per chunk.

Nothing a member computes depends on the chunks: every operation of a segment is
elementwise over the slots and each device's share of a chunk is a multiple of 8 slots
(`work_queue.py`'s docstring), so a member's state is the same bits in whichever chunk
and slot it runs. The host sees the first `size` slots only; the padding's verdicts are
never read (an inactive slot always reports `running`).
"""

import dataclasses

import jax
import numpy as np

from .._core.defaults import LANES
from .queue_step import empty_carry, forget_cells_jit, forget_homes_jit, refill_jit, segment_jit

__all__ = ["SlotChunks", "chunk_size"]


def chunk_size(full: int, quantum: int, pilot: tuple, compact: tuple) -> int:
    """Slots per chunk for a run whose largest batch is `full`: its pilot's size when
    it may have a pilot, else the size of a tail it may compact to, else `full`.
    `pilot`, `compact`: (the factor the batch shrinks by, the least slots per device
    for it), the queue's `(_PILOT, _PILOT_FROM)` and `(_COMPACT, _COMPACT_FROM)`;
    `quantum`: `LANES` slots per device."""
    devices = quantum // LANES
    for parts, least in (pilot, compact):
        if full >= least * devices:
            return max(quantum, -(-(full // parts) // quantum) * quantum)
    return full


class SlotChunks:
    """The slots of the current batch as device arrays, `chunk` slots per carry
    (module docstring). `put(tree)` places a tree batch-sharded; `model_of(group)` is
    the model of slots whose groups are `group` (numpy, one chunk), placed."""

    def __init__(self, plan, dtype, chunk: int, put, model_of):
        self.plan, self.dtype, self.chunk = plan, dtype, chunk
        self.put, self.model_of = put, model_of
        self.carries: list = []
        self.models: list = []
        self.active = np.zeros(0, bool)
        self._read: dict = {}

    def _parts(self):
        return [slice(i * self.chunk, (i + 1) * self.chunk) for i in range(len(self.carries))]

    def _count(self, size: int) -> int:
        return -(-size // self.chunk)

    def _pad(self, array: np.ndarray, fill) -> np.ndarray:
        """`array` (..., size) padded along its last axis to the chunks' slots."""
        extra = len(self.carries) * self.chunk - array.shape[-1]
        pad = np.full((*array.shape[:-1], extra), fill, array.dtype)
        return np.concatenate([array, pad], axis=-1)

    def empty(self, size: int) -> None:
        """A batch of `size` empty slots."""
        count = self._count(size)
        self.carries = [
            self.put(empty_carry(self.plan, self.chunk, self.dtype)) for _ in range(count)
        ]
        self.models = [None] * count
        self.active = np.zeros(count * self.chunk, bool)

    def gather(self, index: np.ndarray, active: np.ndarray) -> None:
        """A batch whose slot i is the current slot `index[i]`, with the flags `active`
        (one per new slot): copied through the host, a rare step (the pilot's end, a
        tail), which so needs no compile per pair of sizes."""
        host = [jax.tree_util.tree_map(np.asarray, carry) for carry in self.carries]
        whole = jax.tree_util.tree_map(lambda *leaves: np.concatenate(leaves, -1), *host)
        count = self._count(len(index))
        index = np.concatenate([index, np.full(count * self.chunk - len(index), index[0])])
        flags = np.zeros(count * self.chunk, bool)
        flags[: len(active)] = active
        self.carries = []
        for i in range(count):
            part = index[i * self.chunk : (i + 1) * self.chunk]
            carry = jax.tree_util.tree_map(lambda leaf: np.take(leaf, part, axis=-1), whole)
            carry = dataclasses.replace(carry, active=flags[i * self.chunk : (i + 1) * self.chunk])
            self.carries.append(self.put(carry))
        self.models = [None] * count
        self.active = flags

    def refill(self, mask, y0, group, active, limit) -> None:
        """Slots `mask` (size,) emptied and given the members of states `y0` (n, size),
        `group` and `limit` (size,); `active` (size,) every slot's new flag. Chunks
        where nothing changes are left as they are."""
        mask, y0 = self._pad(mask, False), self._pad(y0, 0)
        group, active = self._pad(group, 0), self._pad(active, False)
        limit = self._pad(limit, 0)
        for i, part in enumerate(self._parts()):
            if not mask[part].any() and np.array_equal(active[part], self.active[part]):
                continue
            placed = self.put((mask[part], y0[:, part], group[part], active[part], limit[part]))
            self.carries[i] = refill_jit(self.plan, self.carries[i], *placed)
            if mask[part].any():
                self.models[i] = None
        self.active = active

    def segment(self, group: np.ndarray, tables, numbers) -> dict:
        """One segment of every chunk; the report's arrays (numpy) of the first
        `len(group)` slots: `code` and `entry`, and `period`, `winding`, `point` read
        when asked for (`report(name)`). `group` (size,): the slots' groups."""
        size = len(group)
        group = self._pad(group, 0)
        reports = []
        for i, part in enumerate(self._parts()):
            if self.models[i] is None:
                self.models[i] = self.model_of(group[part])
            self.carries[i], report = segment_jit(
                self.plan, self.models[i], self.carries[i], tables, numbers
            )
            reports.append(report)
        self._reports = reports
        self._read = {}
        return {name: self.report(name, size) for name in ("code", "entry")}

    def report(self, name: str, size: int) -> np.ndarray:
        """The last segment's report `name` of the first `size` slots, batch last."""
        return np.concatenate([np.asarray(r[name]) for r in self._reports], axis=-1)[..., :size]

    def read(self, name: str, slot: int) -> np.ndarray:
        """The carry's field `name` of one slot (batch axis dropped), after the last
        segment; each chunk's array is read from the device once per segment."""
        i = slot // self.chunk
        if (name, i) not in self._read:
            self._read[name, i] = np.asarray(getattr(self.carries[i], name))
        return self._read[name, i][..., slot % self.chunk]

    def field(self, name: str, size: int) -> np.ndarray:
        """The carry's field `name` of the first `size` slots, batch last."""
        return np.concatenate([np.asarray(getattr(c, name)) for c in self.carries], axis=-1)[
            ..., :size
        ]

    def forget_cells(self) -> None:
        self.carries = [forget_cells_jit(self.plan, carry) for carry in self.carries]

    def forget_homes(self) -> None:
        self.carries = [forget_homes_jit(self.plan, carry) for carry in self.carries]
