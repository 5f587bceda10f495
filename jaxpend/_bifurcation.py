"""Orbit (bifurcation) diagrams: stroboscopic samples against one swept parameter.

For each value of the swept parameter, the `samples` states after `transient` drive
periods, with the detected period and winding: ChaosTools' `orbitdiagram`, batched.
"""

import diffrax

from ._orbit import OrbitSweep, split_parameters, sweep_orbits
from ._periods import MAX_PERIOD
from ._stepping import DEFAULT_SOLVER, DEFAULT_STEPS_PER_PERIOD

__all__ = ["bifurcation"]


def bifurcation(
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
    """The orbit diagram over one swept parameter, e.g.
    `bifurcation(A=np.linspace(1.3, 1.5, 2000))`.

    **Arguments:**

    - `**parameters`: `g, L, beta, A, omega, theta0, v0` (paper's values by default):
      exactly one of them a 1-D array of several values (the swept axis), the others
      numbers.
    - `transient`: drive periods discarded first (default 300).
    - `samples`: states kept, one per drive period (default 200, >= 2).
    - `chunk_size`: members per chunk (default: sized to the memory).
    - `precision`, `solver`, `steps_per_period`: "float64", Dopri8, 32.
    - `tol`, `max_period`: period detection (default 1e-6 in float64; 64, capped at
      samples // 2).
    - `memory_fraction`, `checkpoint`, `resume`, `quiet`: see `jaxpend.run_sweep`.

    **Returns:** an `OrbitSweep` with `theta`, `v` of shape (n, samples) and `period`,
    `winding`, `rotating`, `status` of shape (n,).

    **Raises:** `ValueError` unless exactly one parameter is swept, or for bad values.
    """
    grid = split_parameters(parameters)
    if len(grid.axes) != 1:
        raise ValueError(
            "bifurcation needs exactly one swept parameter (an array of several "
            f"values), got {len(grid.axes)}: {list(grid.axes) or 'none'}; "
            "use period_map for two"
        )
    return sweep_orbits(
        grid,
        transient=transient,
        samples=samples,
        keep_samples=True,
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
        desc="bifurcation",
    )
