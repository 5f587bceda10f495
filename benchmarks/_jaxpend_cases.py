"""pybasin's case studies with jaxpend's `find_attractors` (the settings pybasin uses:
the same equations, the same boxes, N = 10000 uniform random initial states), one
whole process each; prints one JSON line. Called by `attractors_pybasin.py`.

The torque pendulum theta'' = -alpha theta' + T - K sin theta is autonomous: its
`drive_period` is only the sampling period of the section (2 pi). Its fixed point is a
period-1 attractor of that section and its rotating limit cycle an invariant circle
(not a finite cycle), which the recurrence test finds as a non-periodic attractor
(lambda_1 = 0: "quasi-periodic").

    python benchmarks/_jaxpend_cases.py duffing [n] [compile-cache folder]
"""

import json
import os
import sys
import time

START = time.perf_counter()
# One XLA CPU device per core, as the command line makes them.
os.environ.setdefault("XLA_FLAGS", f"--xla_force_host_platform_device_count={os.cpu_count()}")

from typing import ClassVar  # noqa: E402

import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import jaxpend  # noqa: E402
from jaxpend._basins.set_distance import pairwise  # noqa: E402
from jaxpend.models._base import as_parameter  # noqa: E402

TEMPLATES = {
    "duffing": {"y1": (-0.21, 0.02), "y2": (1.05, 0.77), "y3": (-0.67, 0.02),
                "y4": (-0.46, 0.30), "y5": (-0.43, 0.12)},
    "pendulum": {"FP": (0.4, 0.0), "LC": (2.7, 0.0)},
}  # fmt: skip


class TorquePendulum(jaxpend.DrivenModel):
    """theta'' = -alpha theta' + T - K sin theta (pybasin's pendulum case), sampled
    every 2 pi s."""

    alpha: jnp.ndarray = eqx.field(default=0.1, converter=as_parameter)
    T: jnp.ndarray = eqx.field(default=0.5, converter=as_parameter)
    K: jnp.ndarray = eqx.field(default=1.0, converter=as_parameter)

    state_names: ClassVar[tuple] = ("theta", "v")
    angles: ClassVar[tuple] = (0,)
    initial_state: ClassVar[tuple] = (0.4, 0.0)

    @property
    def drive_period(self):
        return jnp.asarray(2 * jnp.pi)

    def __call__(self, t, y, args=None):
        theta, v = y[0], y[1]
        return jnp.stack(
            jnp.broadcast_arrays(v, -self.alpha * v + self.T - self.K * jnp.sin(theta))
        )


def run(case, n, cache=None):
    if cache:  # the command line's persistent compile cache, in a folder of its own
        os.environ["JAXPEND_CACHE_DIR"] = cache
        from jaxpend.cli._compile_cache import enable_compile_cache

        enable_compile_cache()
    if case == "duffing":
        model = jaxpend.Duffing(delta=0.08, alpha=0.0, beta=1.0, gamma=0.2, omega=1.0)
        box = {"x0": (-1.0, 1.0), "v0": (-0.5, 1.0)}
    else:
        model = TorquePendulum()
        shift = float(np.arcsin(0.5))
        box = {"theta0": (-np.pi + shift, np.pi + shift), "v0": (-10.0, 10.0)}
    result = jaxpend.find_attractors(model, samples=n, seed=0, **box)
    seconds = time.perf_counter() - START
    # Which attractor each of pybasin's templates reaches (for the labels; not timed).
    names = list(TEMPLATES[case])
    reached = jaxpend.find_attractors(model, y0=np.asarray(list(TEMPLATES[case].values())))
    labels = {}
    for name, label in zip(names, np.asarray(reached.labels).reshape(-1)):
        if label <= 0:
            continue
        target = reached[int(label)]
        # The nearest attractor of the same kind: cycles by their points, non-periodic
        # sets (sampled differently in the two runs) by their mean nearest-point distance.
        candidates = [
            (float(np.mean(pairwise(target.points, a.points, model.angles).min(axis=1))), a.id)
            for a in result.attractors
            if a.kind == target.kind and a.period == target.period
        ]
        if candidates:
            labels[name] = min(candidates)[1]
    return {
        "case": case,
        "n": n,
        "seconds": seconds,
        "attractors": [a.summary(max_points=4) for a in result.attractors],
        "unsettled": result.unsettled,
        "diverged": result.diverged,
        "template_ids": labels,
        "cost": result.cost,
    }


if __name__ == "__main__":
    case = sys.argv[1]
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 10000
    print(json.dumps(run(case, n, sys.argv[3] if len(sys.argv) > 3 else None)))
