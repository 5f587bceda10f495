"""`find_attractors` and `basins_fractions`: the attractors a batch of initial states
reaches, found rather than assumed (Attractors.jl's names).

## Description

Every initial state is a member of one work queue (`work_queue.py`): a batch of slots
integrated segment by segment (8 drive periods, fixed-step Dopri8 as every sweep),
each member tested after each segment on the device:

1. **Home.** A member whose last `consecutive` (3) stroboscopic samples lie within
   `home_tol` (1e-2) of the cycle of a periodic attractor already found, or whose last
   `chaotic_hits` (16) samples lay in the cells of a non-periodic one, has reached it:
   it stops, and its slot takes the next member of the queue.
2. **Periodic.** A member whose samples repeat with some lag p <= `max_period`
   (64), within `tol` (1e-6), over max(p, `min_repeat`) comparisons, has settled on a
   cycle (`settled.py`). Cycles with the same period and winding whose points of
   smallest first component agree within `match_tol` are one attractor, the rule of
   `jaxpend.basins`, so the labels are the same as `basins`' wherever both settle.
3. **Non-periodic** (chaotic, quasi-periodic, a cycle longer than `max_period`): the
   recurrence test of Attractors.jl on a coarse grid over the section (`cells`, 32 x
   32 over `box`): after `recurrences` (100) consecutive samples in cells the member
   had visited before, the cells of its next `locate` (128) samples are its
   attractor's set. Sets that share a cell are one attractor (a union-find: partial
   sets of one chaotic attractor, located by different members, are joined). Its
   first `witnesses` (8) members run on to `max_periods`: one that leaves it shows a
   chaotic transient, which is dropped and its members resumed (`witnesses.py`).
4. **Diverged**: a state that is not finite, or beyond `horizon` in a non-angle
   component. **Unsettled**: none of the above after `max_periods` (2000).

Then lambda_1 of each non-periodic attractor (of all with `lyapunov=True`) from a short
tangent pass started on it, which names its kind (`attractor_lyapunov.py`).

## Failure modes

- Two non-periodic attractors closer than about two cells are one (their sets, dilated
  by a cell for the home test, touch): refine `cells` or set the `box`.
- A chaotic transient (near a crisis) or a sticky region passes the recurrence test;
  the witnesses catch one that ends within `max_periods`. One whose witnesses all
  outlive `max_periods` stays an attractor within that horizon: raise `max_periods`.
- A cycle whose multiplier is within ~1e-3 of 1 (beside a bifurcation) converges too
  slowly for `tol` over `min_repeat` comparisons to place it within `match_tol`: such a
  member can be labelled as a separate cycle, or unsettled.
- A member within `home_tol` of a known cycle is taken to converge to it; one that
  then leaves (an attractor whose basin is thinner than `home_tol` beside its cycle)
  would be mislabelled. Lower `home_tol` to check.
- More than 8 periodic or 4 non-periodic attractors at one parameter value: the rest
  are found and labelled, but their members run until they settle by themselves.
- Fractions of rare attractors: one with a basin share well below 1 / N may not be
  reached at all.

## Performance notes

A member costs the periods it needs (a settled pendulum member: 8-24 periods) rather
than a fixed transient, and a whole grid costs the sum of its members' needs: 20-50x
less than `basins` on a grid whose members settle quickly (benchmarks/README.md).
The first members of a parameter value pay for finding its attractors (a periodic one
after 17+ periods, a chaotic one after a few hundred to a few thousand).
"""

from .attractor_result import Attractors, group_result
from .attractor_settings import AttractorSettings
from .initial_states import initial_states, model_with, split_names
from .search import search
from .work_queue import Members

__all__ = ["find_attractors", "basins_fractions"]

_SETTINGS = tuple(f.name for f in AttractorSettings.__dataclass_fields__.values())


def _template(model):
    from ..models import DampedDrivenPendulum

    return DampedDrivenPendulum() if model is None else model


def find_attractors(model=None, *, y0=None, samples=None, seed=0, **keywords) -> Attractors:
    """The attractors reached from a batch of initial states (module docstring), e.g.
    `find_attractors(A=1.35, theta0=np.linspace(-3.14, 3.14, 512), v0=np.linspace(-3,
    3, 512))` or `find_attractors(Duffing(...), x0=(-1, 1), v0=(-0.5, 1),
    samples=10000)`.

    **Arguments:**

    - `model`: any `DrivenModel` (default `DampedDrivenPendulum()`).
    - `y0`: explicit initial states (N, n); or `samples` (N) random states, uniform in
      the boxes given as `name=(lower, upper)`, from `numpy.random.default_rng(seed)`
      (`seed` 0); or neither: a grid, components as arrays (`theta0=..., v0=...`).
      Components not given take the model's default initial state.
    - `**keywords`: the model's parameters as numbers, and the settings of
      `AttractorSettings` (`steps_per_period` 32, `precision` "float64", `tol`,
      `max_period` 64, `min_repeat` 16, `match_tol` 1e-3, `segment` 8, `home_tol`,
      `consecutive` 3, `max_periods` 2000, `cells`, `box`, `recurrences` 100, `locate`
      128, `chaotic_hits` 16, `witnesses` 8, `horizon` 1e6, `batch`, `lyapunov` None,
      `lyapunov_periods` 500, `quiet` True).

    **Returns:** an `Attractors`: the attractors (id, kind, period, winding, points,
    fraction and its standard error, lambda_1), the labels of the initial states
    (1..K, 0 unsettled, -1 diverged), the unsettled and diverged shares.

    **Raises:** `InputError` for an unknown keyword, a parameter given as a range (use
    `global_continuation`), an empty box, a `y0` of the wrong shape or a bad setting.
    """
    model = _template(model)
    settings_kw, state_kw, param_kw = split_names(model, keywords, _SETTINGS)
    settings = AttractorSettings(**settings_kw)
    model = model_with(model, param_kw)
    init = initial_states(model, state_kw, samples=samples, seed=seed, y0=y0)
    run = search(Members(model, {}, init.states, 1), settings, desc="attractors")
    return group_result(run, 0, init)


def basins_fractions(model=None, *, y0=None, samples=None, seed=0, **keywords) -> dict:
    """{label: share of the members} of the attractors reached (Attractors.jl's
    `basins_fractions`): 1..K the attractors, 0 the unsettled and -1 the diverged where
    there are any. The arguments are `find_attractors`'s, whose result also has each
    share's standard error and the attractors themselves.

    **Raises:** as `find_attractors`.
    """
    return find_attractors(model, y0=y0, samples=samples, seed=seed, **keywords).fractions
