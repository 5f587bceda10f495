"""`Sweep`: the result of every sweep driver, whatever the model and the observables."""

import dataclasses

import numpy as np

from .._core.labelled import attach, to_dataset
from .._core.status import STATUS_NAMES, STATUS_OK
from .labels import sweep_labels

__all__ = ["Sweep", "describe_failures", "status_blocks"]

# Outputs that only some sweeps compute: None, rather than an error, where absent.
_OPTIONAL_OUTPUTS = ("lambda_max", "lambda_2", "spectrum", "period", "winding", "rotating")


@dataclasses.dataclass(frozen=True)
class Sweep:
    """A sweep's outputs over its grid.

    - `model`: the model's class name; `state_names`: its components; `angles`: the
      indices of those that are angles.
    - `axes`: {name: 1-D values} in axis order; `fixed`: {name: value} for the rest.
    - `data`: {output name: array (*grid, *trailing)}: the observables' outputs (for
      example `theta`, `v` samples, `period`, `winding`, `lambda_max`, `spectrum`) and
      `status` (see `jaxpend.STATUS_NAMES`; failed members hold NaN).
    - `settings`: the `SweepSettings` that produced it; `options` is the part of them
      that determines the results, as a dict (transient, samples, precision, tol, ...).
    - `units`: the model's `units` (the Dataset's `long_name` and `units`); `attrs`:
      more attributes for the Dataset (the command line, the question's options).
    - `store`: the Zarr store the sweep was streamed into (`settings.store`), or None;
      then `data` holds the store's arrays, read from disk when indexed, and `complete`
      says whether every chunk is in it (a worker's share may finish before the others).

    Outputs are also attributes: `result.period`, `result.theta`; an output that was not
    computed is None (`result.lambda_max` without `lyapunov=True`).
    """

    model: str
    state_names: tuple[str, ...]
    axes: dict
    fixed: dict
    data: dict
    settings: object  # SweepSettings
    angles: tuple[int, ...] = ()
    units: dict = dataclasses.field(default_factory=dict)
    attrs: dict = dataclasses.field(default_factory=dict)
    store: object = None  # engine.zarr_store.ZarrStore

    @property
    def options(self) -> dict:
        """The settings that describe the result, in the npz's order."""
        s = self.settings
        return {
            "transient": s.transient,
            "samples": s.samples,
            "periods": s.periods,
            "steps_per_period": s.steps_per_period,
            "precision": s.precision,
            "tol": s.tol,
        }

    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)
        data = self.__dict__.get("data", {})
        if name in data:
            return data[name]
        settings = self.__dict__.get("settings")
        if settings is not None and hasattr(settings, name):
            return getattr(settings, name)
        if name in _OPTIONAL_OUTPUTS or name in self.__dict__.get("state_names", ()):
            return None  # an output this sweep did not compute
        raise AttributeError(f"{type(self).__name__} has no attribute or output {name!r}")

    @property
    def samples(self) -> dict | None:
        """{component: (*grid, samples)} stroboscopic samples, or None when not kept."""
        if self.state_names and self.state_names[0] in self.data:
            return {name: self.data[name] for name in self.state_names}
        return None

    @property
    def sweep(self) -> "Sweep":
        """The sweep itself (every question's result has one: `Basins.sweep`, ...)."""
        return self

    @property
    def grid_shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.axes.values())

    @property
    def failed(self) -> int:
        return sum(int(np.sum(block != STATUS_OK)) for _, block in status_blocks(self.status))

    def failures(self, limit: int = 10) -> str:
        """A one-line account of the failed members, or '' when none failed."""
        return describe_failures(self.data["status"], self.axes, limit=limit)

    @property
    def complete(self) -> bool:
        """Whether every member is computed (False only for a store some of whose
        chunks are still another worker's)."""
        return self.store is None or self.store.complete()

    def loaded(self) -> "Sweep":
        """The sweep with every output in memory (a streamed sweep's store read whole)."""
        if self.store is None:
            return self
        data = {name: np.asarray(value) for name, value in self.data.items()}
        return dataclasses.replace(self, data=data, store=None)

    def labels(self) -> dict:
        """The description of this sweep's Dataset (`_engine/labels.py`)."""
        settings = self.settings
        described = settings.describe() if hasattr(settings, "describe") else self.options
        return sweep_labels(
            model=self.model,
            units=self.units,
            axes=self.axes,
            fixed=self.fixed,
            state_names=self.state_names,
            settings=described,
            trailing={n: np.ndim(v) - len(self.axes) for n, v in self.data.items()},
            attrs=self.attrs,
        )

    def arrays(self) -> dict:
        """Everything as numpy arrays, for `np.savez`: axes and fixed values by name, the
        outputs, the options, `axis_names`, `model`, and the Dataset's description
        (`jaxpend_labels`, see `to_xarray`)."""
        out = {name: np.asarray(values) for name, values in self.axes.items()}
        out.update({name: np.asarray(value) for name, value in self.fixed.items()})
        out.update({name: np.asarray(value) for name, value in self.data.items()})
        for name, value in self.options.items():
            if value is not None:
                out[name] = np.asarray(value)
        out["axis_names"] = np.asarray(list(self.axes), dtype=str)
        out["model"] = np.asarray(self.model)
        return attach(out, self.labels())

    def to_xarray(self):
        """The sweep as an `xarray.Dataset`: dimensions named after the axes (and
        `sample`, `exponent`), coordinates with the model's `long_name` and `units`, the
        model, fixed parameters and settings as attributes. A streamed sweep's Dataset is
        its store's, opened lazily.

        **Raises:** `MissingExtraError` without the extra `jaxpend[xarray]`.
        """
        if self.store is not None:
            from .result_files import open_result

            return open_result(self.store.path, incomplete=not self.complete)
        return to_dataset(self.arrays())


def describe_failures(status: np.ndarray, axes: dict, *, limit: int = 10) -> str:
    """'2 of 16 members failed (non-finite); first: [5] A=1e+300, [9] A=2e+300', or ''.

    `status` has the grid's shape and `axes` its {name: 1-D values} in axis order, so
    each failed member is named by its grid index and its parameter values; a member of
    a grid without axes (a single point) is named "the only point".
    """
    names = list(axes)
    count, size, kinds, where = 0, 0, set(), []
    # Block by block, so that a streamed sweep's status is never read whole.
    for offset, block in status_blocks(status):
        bad = block != STATUS_OK
        count, size = count + int(bad.sum()), size + bad.size
        kinds |= {STATUS_NAMES.get(int(c), str(int(c))) for c in np.unique(block[bad])}
        for index in np.argwhere(bad)[: max(0, limit - len(where))]:
            if not index.size:
                where.append("the only point")
                continue
            index = index.copy()
            index[0] += offset
            values = " ".join(f"{name}={float(axes[name][i]):.6g}" for name, i in zip(names, index))
            where.append(f"{index.tolist()} {values}".strip())
    if not count:
        return ""
    more = ", ..." if count > limit else ""
    return (
        f"{count} of {size} members failed ({', '.join(sorted(kinds))}); "
        f"first: {', '.join(where)}{more}"
    )


def status_blocks(status):
    """(offset along the first axis, block as numpy) of a status array: one block for
    an array in memory, one per row of Zarr chunks for a store's."""
    if not hasattr(status, "chunks") or isinstance(status, np.ndarray) or not np.ndim(status):
        yield 0, np.asarray(status[...] if hasattr(status, "chunks") else status)
        return
    step = max(1, int(status.chunks[0]))
    for start in range(0, status.shape[0], step):
        yield start, np.asarray(status[start : start + step])
