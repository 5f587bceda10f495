"""The sweep drivers: one short function per question, all on one engine.

Each driver takes a model (default: the paper's pendulum) and keywords: any field of the
model or component of its initial state by name (`A=np.linspace(1.3, 1.5, 2000)`,
`x0=0.1`; an array of several values is a grid axis, a number is fixed) and the settings
of `SweepSettings` (transient, samples, periods, steps_per_period, precision, tol,
max_period, chunk_size, memory_fraction, checkpoint, resume, quiet, solver). Its
question (`BIFURCATION`, `PERIOD_MAP`, `LYAPUNOV_MAP`: `questions.SweepQuestion` values)
holds its defaults, the axes it needs and its observables; every observable comes from
the same integration pass.
"""

import numpy as np

from .._core.defaults import LYAPUNOV_MAP_STEPS_PER_PERIOD
from .questions import AxisRule, SweepQuestion, ask, plan
from .result import Sweep

__all__ = [
    "bifurcation",
    "period_map",
    "lyapunov_map",
    "BIFURCATION",
    "PERIOD_MAP",
    "LYAPUNOV_MAP",
]


# The observables are imported when a question is asked (they import JAX; the command
# line reads these questions before it loads JAX).


def _period(settings):
    from .observables import Period

    return Period(tol=settings.tol, max_period=settings.max_period)


def _bifurcation_observables(settings, options):
    from .observables import StroboscopicSamples

    return [StroboscopicSamples(), _period(settings)]


BIFURCATION = SweepQuestion(
    name="bifurcation",
    defaults={"transient": 300, "samples": 200},
    axes=AxisRule(1, "A=np.linspace(1.3, 1.5, 2000) or --A 1.3:1.5:2000"),
    observables=_bifurcation_observables,
    extras=True,
)

PERIOD_MAP = SweepQuestion(
    name="period-map",
    defaults={"transient": 300, "samples": 200},
    axes=AxisRule(2, "--A 1:1.5:200 --omega 0.5:0.8:200"),
    observables=lambda settings, options: [_period(settings)],
    extras=True,
)


def _lyapunov_map_samples(given) -> dict:
    # The window's last 128 states, or all of a shorter window (too short a window is
    # then refused by its own name, periods).
    periods = given.get("periods")
    if "samples" in given or not isinstance(periods, int | np.integer) or periods < 2:
        return {}
    return {"samples": min(128, int(periods))}


def _lyapunov_map_observables(settings, options):
    from .observables import Lyapunov, StroboscopicSamples

    chosen = [StroboscopicSamples()] if options["keep_samples"] else []
    # lambda_2 from the kernel, chunk by chunk, so that a map streamed into a store has
    # it without a pass over the whole result.
    return [*chosen, _period(settings), Lyapunov(second=True)]


LYAPUNOV_MAP = SweepQuestion(
    name="lyapunov-map",
    defaults={
        "transient": 200,
        "samples": 128,
        "periods": 500,
        "steps_per_period": LYAPUNOV_MAP_STEPS_PER_PERIOD,
    },
    defaults_for=_lyapunov_map_samples,
    axes=AxisRule(None, "--A 1:1.6:256 --omega 0.5:1:256"),
    observables=_lyapunov_map_observables,
    options={"keep_samples": False},
    tangents=True,
)


def bifurcation(model=None, *, lyapunov: bool = False, **keywords) -> Sweep:
    """The orbit diagram over one swept parameter, e.g.
    `bifurcation(Duffing(), gamma=np.linspace(0.2, 0.65, 2000), lyapunov=True)`.

    **Arguments:**

    - `model`: a `DrivenModel` (default `DampedDrivenPendulum()`, the paper's values);
      its scalar fields are the defaults of the names not given.
    - `lyapunov`: also the tangent-space spectrum, from the same integration: outputs
      `lambda_max` (n,) and `spectrum` (n, k), averaged over the `periods` window
      (default: the samples).
    - `**keywords`: exactly one model field or initial-state name as a 1-D array of
      several values (the swept axis), others as numbers; and the settings of
      `SweepSettings`: `transient` (300), `samples` (200, >= 2), `periods` (None: the
      samples), `steps_per_period` (32), `precision` ("float64"), `tol` (None: 1e-6 in
      float64), `max_period` (64, capped at samples // 2), `chunk_size`,
      `memory_fraction`, `checkpoint`, `resume`, `quiet` (True), `solver` (Dopri8).

    **Returns:** a `Sweep` with the samples per state component (n, samples), angles
    wrapped, and `period`, `winding`, `rotating`, `status` (n,).

    **Raises:** `InputError` (a `ValueError`) unless exactly one parameter is swept, or
    for bad values.
    """
    grid, settings, rest = plan(model, keywords, BIFURCATION)
    return ask(BIFURCATION, grid, settings, lyapunov=lyapunov, **rest)


def period_map(model=None, *, lyapunov: bool = False, **keywords) -> Sweep:
    """The period (and winding) over two swept parameters, e.g.
    `period_map(A=np.linspace(1, 1.5, 200), omega=np.linspace(0.5, 0.8, 200))`.

    **Arguments:** as `bifurcation`, with exactly two swept parameters (the first given
    is the grid's first axis). Samples are not kept: `period`, `winding`, `rotating`,
    `status`, the cycle point `<component>_c`, and with `lyapunov` `lambda_max` and
    `spectrum`, each of shape (n1, n2).

    **Raises:** `InputError` unless exactly two parameters are swept, or for bad values.
    """
    grid, settings, rest = plan(model, keywords, PERIOD_MAP)
    return ask(PERIOD_MAP, grid, settings, lyapunov=lyapunov, **rest)


def lyapunov_map(model=None, *, keep_samples: bool = False, **keywords) -> Sweep:
    """The Lyapunov spectrum over a grid (any number of swept parameters), with the
    period detected from the same integration, e.g.
    `lyapunov_map(A=np.linspace(1, 1.5, 64), omega=np.linspace(0.5, 0.8, 64))`.

    **Arguments:** `model` and the grid as `bifurcation`; settings as `SweepSettings`
    with the defaults of this question: `transient` 200, `periods` 500 (the averaging
    window), `samples` 128 (the window's last states, for the period; at most the
    window), `steps_per_period` 8; `keep_samples` (False) also returns those samples.

    **Returns:** a `Sweep` with `lambda_max`, `lambda_2` (2-D models and up),
    `spectrum`, `period`, `winding`, `status` over the grid.
    """
    grid, settings, rest = plan(model, keywords, LYAPUNOV_MAP)
    return ask(LYAPUNOV_MAP, grid, settings, keep_samples=keep_samples, **rest)
