"""Period maps: the detected period and winding over a plane of two parameters."""

import diffrax

from ._orbit import OrbitSweep, split_parameters, sweep_orbits
from ._periods import MAX_PERIOD
from ._stepping import DEFAULT_SOLVER, DEFAULT_STEPS_PER_PERIOD

__all__ = ["period_map"]


def period_map(
    *,
    transient: int = 300,
    samples: int = 200,
    chunk_size: int | None = None,
    precision: str = "float64",
    solver: diffrax.AbstractSolver = DEFAULT_SOLVER,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    tol: float | None = None,
    max_period: int = MAX_PERIOD,
    memory_fraction: float = 0.25,
    checkpoint: str | None = None,
    resume: bool = False,
    quiet: bool = True,
    **parameters,
) -> OrbitSweep:
    """The period (and rotation) over two swept parameters, e.g.
    `period_map(A=np.linspace(1, 1.5, 200), omega=np.linspace(0.5, 0.8, 200))`.

    **Arguments:** as `bifurcation`, with exactly two swept parameters; the first is the
    grid's first axis. Samples are not kept (memory grid x 1), only `period`, `winding`,
    `rotating`, `status` and a cycle point `theta_c`, `v_c`.

    **Returns:** an `OrbitSweep` with arrays of shape (n1, n2).

    **Raises:** `ValueError` unless exactly two parameters are swept, or for bad values.
    """
    grid = split_parameters(parameters)
    if len(grid.axes) != 2:
        raise ValueError(
            "period_map needs exactly two swept parameters (arrays of several "
            f"values), got {len(grid.axes)}: {list(grid.axes) or 'none'}"
        )
    return sweep_orbits(
        grid,
        transient=transient,
        samples=samples,
        keep_samples=False,
        solver=solver,
        steps_per_period=steps_per_period,
        precision=precision,
        tol=tol,
        max_period=max_period,
        chunk_size=chunk_size,
        memory_fraction=memory_fraction,
        checkpoint=checkpoint,
        resume=resume,
        quiet=quiet,
        desc="period-map",
    )
