"""The grid the model flags describe: multi-valued flags are axes, in flag order."""

import argparse
import math

import numpy as np

from .._core.errors import InputError
from ..models._catalog import model_info
from ._model_flags import model_from_args
from ._usage_error import UsageError

__all__ = ["GridSpec", "grid_from_args"]


class GridSpec:
    """The grid the model flags describe, checked without JAX: `axes` {name: values}
    in flag order, `fixed` {name: value} for single values, and the model's `info`.

    **Raises:** `UsageError` for a value <= 0 of a parameter that must be positive.
    """

    def __init__(self, args: argparse.Namespace, names=None):
        self.info = model_info(args.model)
        self.axes, self.fixed = {}, {}
        order = [n for n in getattr(args, "_flag_order", []) if names is None or n in names]
        for name in order:
            values = getattr(args, name)
            if name in self.info.positive and not np.all(values > 0):
                bad = float(values[values <= 0][0])
                raise UsageError(f"--{name} must be > 0, got {bad:g}")
            if values.size == 1:
                self.fixed[name] = float(values[0])
            else:
                self.axes[name] = values

    @property
    def state(self) -> tuple:
        return self.info.initial_state_names

    @property
    def shape(self) -> tuple:
        return tuple(v.size for v in self.axes.values())

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    def values_of(self, name: str) -> np.ndarray:
        """Every value `name` takes on the grid (its default when not given)."""
        if name in self.axes:
            return self.axes[name]
        return np.asarray([self.fixed.get(name, self.info.defaults()[name])])

    def grid(self, args: argparse.Namespace):
        """The library's `Grid` (imports JAX)."""
        from .._engine.grid import Grid

        try:
            return Grid(self.axes, self.fixed, model=model_from_args(args))
        except InputError as error:
            raise UsageError(f"--{str(error)}") from None


def grid_from_args(args: argparse.Namespace, names=None):
    """A `Grid` from the model flags: multi-valued flags are axes, in flag order."""
    return GridSpec(args, names).grid(args)
