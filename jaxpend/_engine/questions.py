"""`SweepQuestion`: one question a sweep answers, as a value.

A question is everything that makes `bifurcation` differ from `period_map` or
`lyapunov_map`: its name, its settings' defaults, which axes it needs, the observables
it computes (and whether it takes the registered extras, `extras.py`), and what it makes
of the sweep's arrays. The Python drivers (`drivers.py`) and the command line
(`jaxpend.cli._sweep_command`) both read it: the CLI's defaults, its axis checks and its
driver are the question's, so a setting's default is written once, here or in
`SweepSettings`.

The engine's core is `ask(question, grid, settings, **keywords)`: one kernel from the
question's observables, one `run_sweep`, and the question's `finish`. It takes a `Grid`
the caller has built (the CLI builds it from its flags, the drivers from their
keywords), so nothing splits axes twice.
"""

import dataclasses
from collections.abc import Callable, Mapping

from .._core.errors import InputError
from .extras import EXTRAS, extra_observables
from .settings import SweepSettings

__all__ = ["SweepQuestion", "AxisRule", "ask", "plan", "run"]


@dataclasses.dataclass(frozen=True)
class AxisRule:
    """Which axes a question needs: exactly `count` of them (None: any number), drawn
    from the model's initial state only (`state=True`), with `example` for messages."""

    count: int | None
    example: str
    state: bool = False

    def problem(self, axes, state_names) -> str | None:
        """What is wrong with the axes `axes` (names, in order), or None."""
        axes = list(axes)
        names = ", ".join(axes) or "none"
        if self.state:
            if len(axes) != 2 or not set(axes) <= set(state_names):
                return (
                    f"two of {', '.join(state_names)} swept (a range or several values each) "
                    f"and every other parameter a single value, e.g. {self.example}; got axes "
                    f"{names}"
                )
            return None
        if self.count is not None and len(axes) != self.count:
            word = {1: "one", 2: "two"}.get(self.count, str(self.count))
            plural = "s" if self.count > 1 else ""
            return (
                f"exactly {word} swept parameter{plural} (a range or several values), e.g. "
                f"{self.example}; got {len(axes)}: {names}"
            )
        return None


@dataclasses.dataclass(frozen=True)
class SweepQuestion:
    """One sweep question (module docstring).

    - `name`: the command's name ("bifurcation"); `label`: the progress bar's.
    - `defaults`: this question's settings defaults (the rest are `SweepSettings`'s);
      `defaults_for(given)` may refine them from the settings given (a Lyapunov map's
      samples follow its window).
    - `axes`: the `AxisRule`.
    - `observables(settings, options)`: the question's own observables; `extras`:
      whether the registered extras (`extras.EXTRAS`) may be asked for.
    - `options`: the question's own keywords and their defaults (`keep_samples`,
      `match_tol`).
    - `finish(sweep, grid, options)`: the result from the `Sweep` (default: the
      `Sweep` itself).
    - `tangents`: whether its own observables carry tangent vectors.
    - `check_options(options)`: refuses bad values of the question's own options
      before any work (raises `InputError`).
    - `attrs(options)`: the result's Dataset attributes of this question (its kind,
      its options), known before any work, so that a streamed store has them from the
      start.
    - `streams`: whether a sweep streamed into a store needs only a few chunks in
      memory; False when `finish` reads every output at once (the basins' labels), so
      the whole result is counted against the memory before any work.
    """

    name: str
    defaults: Mapping
    axes: AxisRule
    observables: Callable
    extras: bool = False
    finish: Callable | None = None
    options: Mapping = dataclasses.field(default_factory=dict)
    defaults_for: Callable | None = None
    tangents: bool = False
    check_options: Callable | None = None
    attrs: Callable | None = None
    streams: bool = True

    def settings_defaults(self, given: Mapping) -> dict:
        """The defaults for the settings not in `given`."""
        defaults = dict(self.defaults)
        if self.defaults_for is not None:
            defaults.update(self.defaults_for(given))
        return defaults

    def default(self, name: str):
        """The default of setting `name` for this question (for the CLI's help)."""
        defaults = self.settings_defaults({})
        if name in defaults:
            return defaults[name]
        return SweepSettings.__dataclass_fields__[name].default

    def check_axes(self, grid) -> None:
        problem = self.axes.problem(grid.axes, grid.state)
        if problem:
            raise InputError(f"{self.name} needs {problem}")

    def uses_tangents(self, extras: Mapping) -> bool:
        """Whether the pass will carry tangent vectors (before any JAX is loaded)."""
        return self.tangents or any(
            EXTRAS[name].tangents for name, on in extras.items() if on and name in EXTRAS
        )


def plan(model, keywords: Mapping, question: SweepQuestion):
    """(grid, settings, the other keywords) from a driver's keywords: the model's names
    make the grid, the settings' names the settings (with the question's defaults), and
    the rest (the question's options, extras) is left for `ask`.

    **Raises:** `InputError` for an unknown name (the message lists the model's
    parameters, its initial state, the settings and the question's options) or a bad
    value.
    """
    from ..models import DampedDrivenPendulum
    from .grid import UnknownNameError, split_axes

    model = DampedDrivenPendulum() if model is None else model
    keywords = dict(keywords)
    rest = {name: keywords.pop(name) for name in list(keywords) if name in question.options}
    if question.extras:
        rest.update({name: keywords.pop(name) for name in list(keywords) if name in EXTRAS})
    given = {k: v for k, v in keywords.items() if k in SweepSettings.names()}
    settings, values = SweepSettings.split(keywords, question.settings_defaults(given))
    try:
        grid = split_axes(model, values)
    except UnknownNameError as error:
        allowed = [*SweepSettings.names(), *question.options]
        if question.extras:
            allowed += list(EXTRAS)
        raise UnknownNameError(f"{error}; settings: {', '.join(allowed)}") from None
    return grid, settings, rest


def ask(question: SweepQuestion, grid, settings: SweepSettings, *, attrs=None, **keywords):
    """Answer `question` over `grid`: one pass per chunk on the sweep engine.

    `keywords`: the question's own options (`question.options`) and, where it takes
    them, `name=True` for each registered extra observable wanted. `attrs`: more
    attributes for the result's Dataset (the command line).

    With a store (`settings.store`) the result is in the store. A worker whose share is
    done before the others' gets the `Sweep` (its `complete` False) and no finish: the
    process that completes the store runs the finish, adds its arrays to the store and
    marks it complete.

    **Raises:** `InputError` for axes the question cannot take or an unknown keyword.
    """
    question.check_axes(grid)
    options = dict(question.options)
    options.update({k: keywords.pop(k) for k in list(keywords) if k in question.options})
    allowed = set(EXTRAS) if question.extras else set()
    unknown = sorted(set(keywords) - allowed)
    if unknown:
        raise InputError(f"{question.name} takes no option {unknown[0]!r}")
    if question.check_options is not None:
        question.check_options(options)
    observables = [*question.observables(settings, options), *extra_observables(keywords)]
    own = dict(question.attrs(options)) if question.attrs is not None else {}
    sweep = run(
        grid,
        settings,
        observables,
        desc=question.name,
        attrs={**own, **dict(attrs or {})},
        whole_in_memory=not question.streams,
    )
    store = sweep.store
    if store is not None and len(store.finished()) < store.n_chunks():
        return sweep  # this worker's share is done; the store is not
    result = sweep if question.finish is None else question.finish(sweep, grid, options)
    if store is not None:
        if question.finish is not None:
            from .._core.labelled import schema_of

            arrays = result.arrays()
            store.add_arrays(arrays, schema_of(arrays))
        store.mark_complete()
    return result


def run(
    grid,
    settings: SweepSettings,
    observables,
    *,
    desc: str = "sweep",
    attrs=None,
    whole_in_memory: bool = False,
):
    """`observables` over `grid` (a `Grid`) in one pass per chunk, as a `Sweep`: the
    shared core of every question. `attrs`: more attributes for its Dataset;
    `whole_in_memory`: a streamed sweep's every output will be read at once after."""
    from .kernel import SweepKernel
    from .labels import sweep_labels
    from .result import Sweep
    from .sweep import run_sweep

    kernel = SweepKernel.for_model(grid.model, observables, settings)
    spec = kernel.outputs()
    units = dict(getattr(grid.model, "units", {}) or {})
    attrs = dict(attrs or {})
    labels = None
    if settings.store is not None:
        labels = sweep_labels(
            model=grid.model_name,
            units=units,
            axes=grid.axes,
            fixed=grid.fixed,
            state_names=kernel.state_names,
            settings=settings.describe(),
            trailing={name: len(trailing) for name, (trailing, _) in spec.items()},
            attrs=attrs,
        )
    data = run_sweep(
        grid,
        kernel,
        outputs=spec,
        fingerprint=kernel.describe(),
        desc=desc,
        labels=labels,
        whole_in_memory=whole_in_memory,
        **settings.execution(),
    )
    store = None
    if settings.store is not None:
        from .zarr_store import ZarrStore

        store = ZarrStore(settings.store)
    return Sweep(
        model=grid.model_name,
        state_names=kernel.state_names,
        angles=kernel.angles,
        axes=dict(grid.axes),
        fixed=dict(grid.fixed),
        data=data,
        settings=settings,
        units=units,
        attrs=attrs,
        store=store,
    )
