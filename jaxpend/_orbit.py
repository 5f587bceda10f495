"""The per-point stroboscopic kernel of every explorer sweep, and its result.

For each grid point: integrate `transient` drive periods, take `samples` states one drive
period apart (time in drive periods, so every omega has period 1; see `_stepping.py`),
detect the period (`_periods.py`) and the winding per cycle. The result's memory is
grid x samples (or grid alone, with `keep_samples=False`), never grid x steps.
"""

import dataclasses
import math

import diffrax
import jax.numpy as jnp
import numpy as np

from ._grid import PAPER_VALUES, Grid
from ._models import cast_model
from ._periods import MAX_PERIOD, _detect_period, rotation_number
from ._precision import resolve_dtype
from ._section import _stroboscope
from ._status import STATUS_NAMES, STATUS_OK
from ._stepping import DEFAULT_SOLVER, DEFAULT_STEPS_PER_PERIOD
from ._sweep import run_sweep

__all__ = [
    "OrbitKernel",
    "OrbitSweep",
    "sweep_orbits",
    "default_period_tol",
    "split_parameters",
    "describe_failures",
]

# Period tolerance by precision. float64: see `_periods.py` (integration error < 1e-9 per
# sample, so a settled orbit repeats to ~1e-9; 1e-6 leaves a margin of 1000 and still
# separates distinct points except within ~1e-12 in A of a doubling). float32: one
# rounding of theta ~ 3 * 6e-8 = 2e-7 per step, accumulated over 32 steps and the
# transient's last decay, so 1e-4.
_TOL = {"float64": 1e-6, "float32": 1e-4}


def default_period_tol(precision: str) -> float:
    resolve_dtype(precision)
    return _TOL[precision]


@dataclasses.dataclass(frozen=True)
class OrbitKernel:
    """Stroboscopic sampling, period and winding of one chunk (a `run_sweep` kernel).

    Frozen and hashable by value, so equal kernels share one compile.

    **Outputs** per member: `theta`, `v` (samples,) when `keep_samples`; `period` (int32,
    0 = none found), `winding` (int32, net turns per cycle; for period 0, over the whole
    window), `rotating` (bool: periodic with non-zero winding), `status` (int32), and
    `theta_c`, `v_c`: the cycle's point of smallest wrapped theta among the last
    `period` samples (NaN for period 0), a phase-independent label of the attractor.
    """

    transient: int = 300
    samples: int = 200
    solver: diffrax.AbstractSolver = DEFAULT_SOLVER
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD
    precision: str = "float64"
    tol: float = 1e-6
    max_period: int = MAX_PERIOD
    keep_samples: bool = True

    def __post_init__(self):
        for name, minimum in (
            ("transient", 0),
            ("samples", 2),
            ("steps_per_period", 1),
            ("max_period", 1),
        ):
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, np.integer))
                or value < minimum
            ):
                raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
        resolve_dtype(self.precision)
        if not (math.isfinite(self.tol) and self.tol > 0):
            raise ValueError(f"tol must be finite and > 0, got {self.tol!r}")

    @property
    def effective_max_period(self) -> int:
        # A period p is accepted only after its cycle has been seen twice (2p samples),
        # so that every point of the cycle is checked at least once.
        return max(1, min(self.max_period, self.samples // 2))

    def outputs(self) -> dict:
        dtype = np.dtype(resolve_dtype(self.precision))
        spec = {
            "period": ((), np.int32),
            "winding": ((), np.int32),
            "rotating": ((), np.bool_),
            "status": ((), np.int32),
            "theta_c": ((), dtype),
            "v_c": ((), dtype),
        }
        if self.keep_samples:
            spec = {"theta": ((self.samples,), dtype), "v": ((self.samples,), dtype), **spec}
        return spec

    def describe(self) -> dict:
        return {
            "kind": "orbit",
            "transient": self.transient,
            "samples": self.samples,
            "solver": type(self.solver).__name__,
            "steps_per_period": self.steps_per_period,
            "precision": self.precision,
            "tol": self.tol,
            "max_period": self.effective_max_period,
            "keep_samples": self.keep_samples,
        }

    def __call__(self, model, y0) -> dict:
        dtype = resolve_dtype(self.precision)
        model = cast_model(model, dtype)
        y0 = jnp.asarray(y0, dtype)
        # theta comes back wrapped; turns counts the whole turns between samples.
        wrapped, v, turns, status = _stroboscope(
            model, y0, self.transient, self.samples, self.solver, self.steps_per_period
        )
        period = _detect_period(wrapped, v, jnp.asarray(self.tol, dtype), self.effective_max_period)
        winding = rotation_number(turns, period)
        # The cycle point with the smallest theta among the last `period` samples.
        index = jnp.broadcast_to(jnp.arange(self.samples, dtype=period.dtype), wrapped.shape)
        in_cycle = (index >= self.samples - period[..., None]) & (period[..., None] > 0)
        masked = jnp.where(in_cycle, wrapped, jnp.inf)
        first = jnp.argmin(masked, axis=-1)
        theta_c = jnp.take_along_axis(wrapped, first[..., None], axis=-1)[..., 0]
        v_c = jnp.take_along_axis(v, first[..., None], axis=-1)[..., 0]
        nan = jnp.asarray(jnp.nan, dtype)
        out = {
            "period": period,
            "winding": winding,
            "rotating": (period > 0) & (winding != 0),
            "status": status,
            "theta_c": jnp.where(period > 0, theta_c, nan),
            "v_c": jnp.where(period > 0, v_c, nan),
        }
        if self.keep_samples:
            out["theta"], out["v"] = wrapped, v
        return out


@dataclasses.dataclass(frozen=True)
class OrbitSweep:
    """The result of an orbit sweep over a grid.

    - `axes`: {name: 1-D values} in axis order; `fixed`: {name: value}.
    - `theta`, `v`: stroboscopic samples (*grid, samples), theta wrapped to [-pi, pi);
      None when the samples were not kept.
    - `period` (*grid) int: smallest p in 1..64 with repeating samples, 0 = none.
    - `winding` (*grid) int: net turns per cycle; `rotating` (*grid) bool.
    - `status` (*grid) int (see `jaxpend.STATUS_NAMES`); failed members hold NaN.
    - `theta_c`, `v_c` (*grid): a phase-independent point of each periodic cycle.
    - `transient`, `samples`, `precision`, `tol`.
    """

    axes: dict
    fixed: dict
    period: np.ndarray
    winding: np.ndarray
    rotating: np.ndarray
    status: np.ndarray
    theta_c: np.ndarray
    v_c: np.ndarray
    transient: int
    samples: int
    precision: str
    tol: float
    theta: np.ndarray | None = None
    v: np.ndarray | None = None

    @property
    def failed(self) -> int:
        return int(np.sum(self.status != STATUS_OK))

    def failures(self, limit: int = 10) -> str:
        """A one-line account of the failed members, or '' when none failed."""
        bad = self.status != STATUS_OK
        if not bad.any():
            return ""
        return describe_failures(self.status, self.axes, limit=limit)

    def arrays(self) -> dict:
        """Everything as numpy arrays, for `np.savez`: axes and fixed values by name."""
        out = {name: np.asarray(values) for name, values in self.axes.items()}
        out.update({name: np.asarray(value) for name, value in self.fixed.items()})
        if self.theta is not None:
            out["theta"], out["v"] = self.theta, self.v
        out.update(
            period=self.period,
            rotating=self.rotating,
            winding=self.winding,
            status=self.status,
            theta_c=self.theta_c,
            v_c=self.v_c,
            transient=np.asarray(self.transient),
            samples=np.asarray(self.samples),
            precision=np.asarray(self.precision),
            tol=np.asarray(self.tol),
            axis_names=np.asarray(list(self.axes), dtype=str),
        )
        return out


def describe_failures(status: np.ndarray, axes: dict, *, limit: int = 10) -> str:
    """'2 of 16 members failed (non-finite); first: [5] A=1e+300, [9] A=2e+300', or ''.

    `status` has the grid's shape and `axes` its {name: 1-D values} in axis order, so
    each failed member is named by its grid index and its parameter values.
    """
    status = np.asarray(status)
    bad = status != STATUS_OK
    if not bad.any():
        return ""
    kinds = sorted({STATUS_NAMES.get(int(c), str(int(c))) for c in status[bad]})
    names = list(axes)
    where = []
    for index in np.argwhere(bad)[:limit]:
        values = " ".join(f"{name}={float(axes[name][i]):.6g}" for name, i in zip(names, index))
        where.append(f"{index.tolist()} {values}".strip())
    more = ", ..." if int(bad.sum()) > limit else ""
    return (
        f"{int(bad.sum())} of {bad.size} members failed ({', '.join(kinds)}); "
        f"first: {', '.join(where)}{more}"
    )


def split_parameters(parameters: dict) -> Grid:
    """A `Grid` from keyword parameters: arrays with more than one value are axes (in
    the order given), scalars are fixed. Names: g, L, beta, A, omega, theta0, v0."""
    axes, fixed = {}, {}
    for name, value in parameters.items():
        if name not in PAPER_VALUES:
            raise ValueError(f"unknown parameter {name!r}; allowed: {', '.join(PAPER_VALUES)}")
        if value is None:
            continue
        array = np.asarray(value, dtype=float)
        if array.ndim > 1:
            raise ValueError(f"{name} must be a number or a 1-D array, got shape {array.shape}")
        if array.size == 0:
            raise ValueError(f"{name} is empty; give at least one value")
        if array.ndim == 1 and array.size > 1:
            axes[name] = array
        else:
            fixed[name] = float(array.reshape(-1)[0])
    return Grid(axes, fixed)


def sweep_orbits(
    grid: Grid,
    *,
    transient: int = 300,
    samples: int = 200,
    keep_samples: bool = True,
    solver: diffrax.AbstractSolver = DEFAULT_SOLVER,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    precision: str = "float64",
    tol: float | None = None,
    max_period: int = MAX_PERIOD,
    chunk_size: int | None = None,
    memory_fraction: float = 0.25,
    checkpoint: str | None = None,
    resume: bool = False,
    quiet: bool = True,
    desc: str = "orbits",
) -> OrbitSweep:
    """Stroboscopic samples, periods and windings over a grid (see `OrbitKernel`).

    **Arguments:** `grid`; `transient` drive periods discarded (300); `samples` kept (200,
    >= 2); `keep_samples` (True) stores theta and v; `solver`, `steps_per_period` (Dopri8,
    32); `precision` ("float64"); `tol` (None: 1e-6 for float64, 1e-4 for float32);
    `max_period` (64, capped at samples // 2); and the engine's `chunk_size`,
    `memory_fraction`, `checkpoint`, `resume`, `quiet`, `desc` (see `run_sweep`).
    """
    tol = default_period_tol(precision) if tol is None else float(tol)
    kernel = OrbitKernel(
        transient=transient,
        samples=samples,
        solver=solver,
        steps_per_period=steps_per_period,
        precision=precision,
        tol=tol,
        max_period=max_period,
        keep_samples=keep_samples,
    )
    out = run_sweep(
        grid,
        kernel,
        outputs=kernel.outputs(),
        chunk_size=chunk_size,
        memory_fraction=memory_fraction,
        checkpoint=checkpoint,
        resume=resume,
        fingerprint=kernel.describe(),
        quiet=quiet,
        desc=desc,
    )
    return OrbitSweep(
        axes=dict(grid.axes),
        fixed=dict(grid.fixed),
        period=out["period"],
        winding=out["winding"],
        rotating=out["rotating"],
        status=out["status"],
        theta_c=out["theta_c"],
        v_c=out["v_c"],
        transient=transient,
        samples=samples,
        precision=precision,
        tol=tol,
        theta=out.get("theta"),
        v=out.get("v"),
    )
