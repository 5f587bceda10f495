"""Parameter grids: named axes whose product is flattened into one batch.

Any of the pendulum's parameters (g, L, beta, A, omega) and its initial state (theta0,
v0) can be an axis. The grid's shape is the axes' lengths in the order they were given;
every other name takes its fixed value (the paper's unless overridden).
"""

import math
from collections.abc import Mapping

import numpy as np

from ._models import DampedDrivenPendulum

__all__ = ["Grid", "PARAMETER_NAMES", "STATE_NAMES", "PAPER_VALUES"]

PARAMETER_NAMES = ("g", "L", "beta", "A", "omega")
STATE_NAMES = ("theta0", "v0")
PAPER_VALUES = {
    "g": 10.0,
    "L": 10.0,
    "beta": 0.5,
    "A": 1.0,
    "omega": 2.0 / 3.0,
    "theta0": 0.5,
    "v0": 0.0,
}
_POSITIVE = ("g", "L", "omega")


class Grid:
    """The product of named axes, with every other quantity fixed.

    **Arguments:**

    - `axes`: mapping name -> 1-D array of values, in axis order.
    - `fixed`: mapping name -> float for the names that are not axes (defaults to the
      paper's values for any name in neither).

    **Raises:** `ValueError` for an unknown name, a name that is both an axis and fixed,
    an empty or non-finite axis, or a non-positive g, L or omega.
    """

    def __init__(
        self, axes: Mapping[str, np.ndarray] | None = None, fixed: Mapping[str, float] | None = None
    ):
        axes = dict(axes or {})
        fixed = dict(fixed or {})
        for name in (*axes, *fixed):
            if name not in PAPER_VALUES:
                raise ValueError(f"unknown grid name {name!r}; allowed: {', '.join(PAPER_VALUES)}")
        both = set(axes) & set(fixed)
        if both:
            raise ValueError(f"{sorted(both)} given both as an axis and as a fixed value")
        self.axes = {}
        for name, values in axes.items():
            values = np.asarray(values, dtype=float).reshape(-1)
            if values.size == 0:
                raise ValueError(f"axis {name} is empty")
            _check_values(name, values)
            self.axes[name] = values
        self.fixed = {
            name: float(fixed.get(name, value))
            for name, value in PAPER_VALUES.items()
            if name not in self.axes
        }
        for name, value in self.fixed.items():
            _check_values(name, np.asarray([value]))

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(values) for values in self.axes.values())

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    def flat_values(self, name: str, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Values of `name` for flattened grid points start..stop (C order)."""
        stop = self.size if stop is None else stop
        if name not in self.axes:
            return np.full(stop - start, self.fixed[name])
        index = np.unravel_index(np.arange(start, stop), self.shape or (1,))
        axis = list(self.axes).index(name)
        return self.axes[name][index[axis]]

    def model_and_state(self, start: int = 0, stop: int | None = None):
        """The pendulum and initial state (theta0, v0) for flattened points start..stop."""
        values = {name: self.flat_values(name, start, stop) for name in PAPER_VALUES}
        model = DampedDrivenPendulum(**{name: values[name] for name in PARAMETER_NAMES})
        return model, (values["theta0"], values["v0"])

    def describe(self) -> dict:
        """Plain-Python description (axes as lists, fixed values) for JSON and resume."""
        return {"axes": {k: v.tolist() for k, v in self.axes.items()}, "fixed": dict(self.fixed)}


def _check_values(name, values):
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{name} must be finite, got {float(values[~np.isfinite(values)][0])}")
    if name in _POSITIVE and not np.all(values > 0):
        raise ValueError(f"{name} must be > 0, got {float(values[values <= 0][0]):g}")
