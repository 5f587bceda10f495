"""The results of a continuation: `Branch` (the points, their multipliers, the events)
and `BifurcationEvent` (one located bifurcation).
"""

import dataclasses

import numpy as np

from .._core.labelled import attach, to_dataset
from .labels import branch_labels

__all__ = ["Branch", "BifurcationEvent", "EVENT_KINDS"]


EVENT_KINDS = ("doubling", "fold", "neimark-sacker")


@dataclasses.dataclass(frozen=True)
class BifurcationEvent:
    """A bifurcation located on a branch.

    - `kind`: "doubling", "fold" or "neimark-sacker".
    - `value`: the parameter value; `state`: the orbit's state at t0 there, (n,).
    - `period`: the period of the orbit that bifurcates (before it doubles).
    - `multipliers`: at the located point, complex (n,), by decreasing modulus.
    - `index`: the event lies between branch points index - 1 and index.
    - `located`: Newton on the augmented system converged; if False, `value` is the
      linear interpolation of the test function between the two branch points.
    - `error`: the last Newton correction in the parameter (an estimate of how far
      `value` is from the root of the discrete map; not the integrator's error).
    """

    kind: str
    value: float
    state: np.ndarray
    period: int
    multipliers: np.ndarray
    index: int
    located: bool
    error: float

    def to_json(self) -> dict:
        return {
            "kind": self.kind,
            "period": int(self.period),
            "value": float(self.value),
            "state": [float(v) for v in self.state],
            "multipliers": [[float(m.real), float(m.imag)] for m in self.multipliers],
            "located": bool(self.located),
        }


@dataclasses.dataclass(frozen=True)
class Branch:
    """A continued branch of period-`period` orbits.

    - `parameter`: the name of the continued parameter; `values`: its value at each
      point, (N,).
    - `states`: the orbit's state at t0 at each point, angles wrapped, (N, n);
      `points`: all p points of the orbit at each point, (N, p, n).
    - `multipliers`: Floquet multipliers at each point, complex (N, n), by decreasing
      modulus; `stable`: (N,) bool.
    - `events`: the located bifurcations, in branch order.
    - `complete`: the branch reached `stop`; else `message` says what stopped it, where.
    - `state_names`: the model's state components; `fixed`: the other parameters.
    - `provenance`: how it was computed (`labels.provenance`), for its Dataset.
    """

    parameter: str
    period: int
    values: np.ndarray
    states: np.ndarray
    points: np.ndarray
    multipliers: np.ndarray
    stable: np.ndarray
    events: tuple[BifurcationEvent, ...]
    complete: bool
    message: str
    state_names: tuple[str, ...]
    fixed: dict
    provenance: dict = dataclasses.field(default_factory=dict)

    def to_xarray(self):
        """The branch as an `xarray.Dataset`: along `point`, the continued parameter as
        a coordinate, states, points (`phase`, `component`), multipliers, stability;
        the events along `event`; period, completeness and settings as attributes.

        **Raises:** `MissingExtraError` without the extra `jaxpend[xarray]`.
        """
        return to_dataset(self.arrays())

    def arrays(self) -> dict:
        """The branch as the npz dict the CLI writes (with its Dataset's description)."""
        kinds = np.array([EVENT_KINDS.index(e.kind) for e in self.events], np.int32)
        out = {
            "parameter": np.array(self.parameter),
            "period": np.array(self.period),
            "values": self.values,
            "states": self.states,
            "points": self.points,
            "multipliers": self.multipliers,
            "stable": self.stable,
            "event_kind": kinds,
            "event_kind_names": np.array(EVENT_KINDS),
            "event_value": np.array([e.value for e in self.events], float),
            "event_state": np.array([e.state for e in self.events], float).reshape(
                len(self.events), len(self.state_names)
            ),
            "event_located": np.array([e.located for e in self.events], bool),
            "complete": np.array(self.complete),
            "message": np.array(self.message),
            "reason": np.array(self.reason),
            **{name: np.array(value) for name, value in self.fixed.items()},
        }
        return attach(out, branch_labels(self))

    @property
    def reason(self) -> str:
        """Why the branch stopped early ("" when it reached `stop`)."""
        return "" if self.complete else self.message

    def to_json(self) -> dict:
        return {
            "parameter": self.parameter,
            "period": int(self.period),
            "points": int(len(self.values)),
            "start": float(self.values[0]) if len(self.values) else None,
            "end": float(self.values[-1]) if len(self.values) else None,
            "events": [e.to_json() for e in self.events],
            "complete": bool(self.complete),
            "message": self.message,
            "reason": self.reason,
        }
