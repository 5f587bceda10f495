"""The programs that are queued many at a time hold no communication between devices.

The sweep engine queues its chunks and the attractor queue its segments (one call per
chunk of slots, up to 16 a round) without waiting for each, sharded over the host's
devices. On XLA's CPU backend a program that holds a collective (all-reduce,
all-gather, ...) aborts the process once enough such executions are queued at once:
each device's part blocks a thread of the shared pool at the rendezvous until the
others arrive, and they cannot ("Termination timeout for all reduce", exit 134; the
attractor queue's segment did so with 64 chunks a round, when its batch-wide tests
were all-reduces and its tables were split over the devices). So neither program may
hold one: its members are independent, and each device computes its own.

The session has two host devices (conftest.py), so both programs are the sharded ones.
"""

import diffrax
import numpy as np
from helpers import SHORT_SWEEP

import jaxpend

COLLECTIVES = ("all-reduce", "all-gather", "all-to-all", "collective-permute", "reduce-scatter")


def _collectives(compiled_text: str) -> list[str]:
    return [
        op for op in COLLECTIVES if f" {op}(" in compiled_text or f" {op}-start(" in compiled_text
    ]


def test_an_attractor_segment_on_two_devices_holds_no_collective(monkeypatch):
    # The queue as find_attractors runs it (its tables, carries and models placed as
    # the queue places them), on 16 states in one chunk split over the two devices.
    # Heun steps: the claim is about what surrounds the step (Dopri8's segment runs in
    # test_attractors.py).
    import jaxpend._basins.slot_chunks as slot_chunks

    texts = []
    segment = slot_chunks.segment_jit

    def spy(plan, model, carry, *arrays):
        if not texts:
            text = segment.lower(plan, model, carry, *arrays).compile().as_text()
            texts.append((text, len(carry.y.sharding.device_set)))
        return segment(plan, model, carry, *arrays)

    monkeypatch.setattr(slot_chunks, "segment_jit", spy)
    model = jaxpend.DampedDrivenPendulum(A=1.35)
    y0 = np.stack([np.linspace(-3, 3, 16), np.zeros(16)], axis=1)
    found = jaxpend.find_attractors(model, y0=y0, solver=diffrax.Heun(), max_periods=64)
    assert len(found.labels) == 16 and len(texts) == 1
    text, devices = texts[0]
    assert devices == 2  # the slots split over the devices: the program that could wait
    assert _collectives(text) == []


def test_a_sweep_chunk_on_two_devices_holds_no_collective(monkeypatch):
    # The suite's short sweep (helpers.SHORT_SWEEP, 16 members, one chunk split over the
    # two devices): the program of every test that runs it.
    import jaxpend._engine.executor as executor

    texts = []
    apply = executor._apply_jit

    def spy(kernel, model, y0):
        text = apply.lower(kernel, model, y0).compile().as_text()
        texts.append((text, len(y0.sharding.device_set)))
        return apply(kernel, model, y0)

    monkeypatch.setattr(executor, "_apply_jit", spy)
    jaxpend.bifurcation(A=np.linspace(1.3, 1.5, 16), quiet=True, **SHORT_SWEEP)
    assert len(texts) == 1
    text, devices = texts[0]
    assert devices == 2  # the chunk split over the devices
    assert _collectives(text) == []
