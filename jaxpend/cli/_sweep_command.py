"""The sweep subcommands (bifurcation, period-map, basins, lyapunov-map), one value each.

A `SweepCommand` is the library's `SweepQuestion` (its defaults, its axes, its
observables, its driver: `jaxpend._engine.questions.ask`) plus what only a command line
has: its help, its figure, its JSON summary and its one-line report. Every sweep
command has the same shape: model flags (`--model` and the model's fields), the
settings flags of `SweepSettings` with the question's defaults shown, one flag per
registered extra observable where the question takes them (`--lyapunov`), `--out`,
`--plot`, `--json`, `--quiet`, `--resume`/`--checkpoint`. It checks its axes and every
output path before any work, builds the grid and the one `SweepSettings` record from
the flags given (nothing else: the question's defaults are the only ones), asks the
question, then `finish_sweep`: write the npz atomically, only then drop the checkpoint
(so a crash in between loses nothing), draw the figure, and name failed members.

- `--resume` continues an interrupted sweep from its checkpoint, `--checkpoint DIR`
  (default: `OUT.partial/` beside `--out`). Finished chunks are kept there until the
  output has been written; a run without `--resume` refuses to overwrite them.
- `--out` by extension (`_engine/result_files.py`): `.npz` (the default, any other
  name too), `.nc` netCDF-4, `.zarr` a Zarr store that every chunk is written into as
  it finishes: the store is its own checkpoint, the result is never held in memory,
  and `--worker I/N` computes only the I-th of N shares of its chunks, beside the other
  workers (docs/explorer.md, "Workers"). `.nc` and `.zarr` need `jaxpend[xarray]`.
- Several processes: see `init_distributed` (docs/explorer.md).
"""

import dataclasses
import os
from collections.abc import Callable

from .._basins.basins import BASINS
from .._core.errors import InputError
from .._engine.drivers import BIFURCATION, LYAPUNOV_MAP, PERIOD_MAP
from .._engine.extras import EXTRAS
from .._engine.questions import SweepQuestion
from .._engine.settings import SweepSettings
from ._grid_spec import GridSpec
from ._model_flags import add_model_flags
from ._option_flags import add_option_flags, given_options
from ._outputs import add_output_flags, command_attrs, print_json
from ._run_time import add_force_flag, check_run_time
from ._sweep_outputs import check_sweep_paths, finish_sweep, report_store, stream_settings
from ._usage_error import UsageError

__all__ = [
    "SweepCommand",
    "COMMANDS",
    "init_distributed",
    "basin_measures_report",
]

# The settings every sweep command takes as flags (precision comes with the outputs).
_SETTINGS_FLAGS = (
    "transient",
    "samples",
    "periods",
    "steps_per_period",
    "tol",
    "max_period",
    "chunk_size",
    "checkpoint",
    "resume",
)


@dataclasses.dataclass(frozen=True)
class SweepCommand:
    """One sweep subcommand.

    - `question`: the library's `SweepQuestion` (name, defaults, axes, driver).
    - `help`, `description`: as argparse shows them; `out_default`: --out's default
      (None: the command's name as an npz, `period-map` -> `period_map.npz`).
    - `options`: `(flag, keyword, help)` switches for the question's own options.
    - `check(spec, args)`: an error message or None, for what only the command line
      asks (a figure needs certain axes), applied before any work.
    - `plot(result, path)`; `summary(result, spec)`: JSON fields; `line(result, spec)`:
      the one-line report.
    - `reports`: `(flag, help, report)` switches the command line answers itself from
      the result, after the sweep (`--measures`): `report(result)` gives a JSON key, its
      value and lines for the text report.
    """

    question: SweepQuestion
    help: str
    description: str
    plot: Callable
    summary: Callable
    line: Callable
    out_default: str | None = None
    options: tuple = ()
    check: Callable | None = None
    reports: tuple = ()

    @property
    def name(self) -> str:
        return self.question.name

    @property
    def out_file(self) -> str:
        """--out's default (see `out_default`)."""
        return self.out_default or self.name.replace("-", "_") + ".npz"

    def add_parser(self, subparsers, model_name: str):
        parser = subparsers.add_parser(self.name, help=self.help, description=self.description)
        add_model_flags(parser, model_name)
        group = parser.add_argument_group("sweep")
        defaults = {name: self.question.default(name) for name in _SETTINGS_FLAGS}
        add_option_flags(group, _SETTINGS_FLAGS, defaults, given_only=True)
        group.add_argument("--quiet", action="store_true", help="no progress output")
        group.add_argument("--plot", default=None, metavar="PNG", help="also draw the figure")
        for flag, _, text in self._switches():
            group.add_argument(flag, action="store_true", help=text)
        for flag, text, _ in self.reports:
            group.add_argument(flag, action="store_true", help=text)
        group.add_argument(
            "--worker",
            default=None,
            metavar="I/N",
            help="compute only share I of N (0 <= I < N) of the chunks of a .zarr --out, "
            "beside the other workers (a Slurm array, Dask or Ray tasks, background jobs)",
        )
        add_force_flag(group)
        add_output_flags(
            parser,
            out_default=self.out_file,
            out_help=f"output (default {self.out_file}): .npz, .nc (netCDF-4) or .zarr "
            "(a Zarr store written chunk by chunk); .nc and .zarr need jaxpend[xarray]",
        )
        parser.set_defaults(func=self.run)
        return parser

    def _asked_reports(self, args) -> list[str]:
        """The flags of `reports` given on this command line."""
        return [flag for flag, _, _ in self.reports if getattr(args, flag[2:].replace("-", "_"))]

    def _switches(self):
        """(flag, keyword, help) of the question's options and of the extras it takes."""
        extras = [(f"--{n.replace('_', '-')}", n, e.help) for n, e in EXTRAS.items()]
        return (*self.options, *(extras if self.question.extras else ()))

    def settings(self, args, checkpoint: str | None) -> SweepSettings:
        """The one settings record of this run, from the flags given (no JAX)."""
        given = given_options(args, _SETTINGS_FLAGS)
        given.update(checkpoint=checkpoint, precision=args.precision, quiet=args.quiet)
        given.update(stream_settings(args))
        try:
            return SweepSettings(**{**self.question.settings_defaults(given), **given})
        except InputError as error:
            raise UsageError(f"--{str(error).replace('_', '-', 1)}") from None

    def run(self, args) -> int:
        # Every argument is checked before JAX is imported; `jax.distributed` must start
        # before anything creates JAX's backend (building the grid's models does).
        spec = GridSpec(args)
        problem = self.question.axes.problem(spec.axes, spec.state)
        if problem is None and self.check is not None:
            problem = self.check(spec, args)
        if problem:
            raise UsageError(f"{self.name} needs {problem}")
        checkpoint = check_sweep_paths(args)
        settings = self.settings(args, checkpoint)
        for flag in self._asked_reports(args):
            if settings.store is not None:
                raise UsageError(
                    f"{flag} needs the whole result in memory, but a .zarr --out is written "
                    f"chunk by chunk; allowed: an .npz or .nc --out, got {args.out!r}"
                )
        keywords = {keyword: getattr(args, keyword) for _, keyword, _ in self._switches()}
        check_run_time(
            args,
            members=spec.size,
            periods=settings.transient + settings.periods,
            steps_per_period=settings.steps_per_period,
            companions=len(spec.state) if self.question.uses_tangents(keywords) else 0,
            flags="--transient, --periods, --samples or the grid",
        )
        init_distributed()
        from .._engine.questions import ask

        result = ask(
            self.question, spec.grid(args), settings, attrs=command_attrs(args), **keywords
        )
        import jax

        if jax.process_index() != 0:
            return 0
        sweep = result.sweep
        if settings.store is not None:
            return report_store(args, self, result, spec)
        finish_sweep(
            args,
            self.name,
            result.arrays(),
            checkpoint,
            plot=lambda path: self.plot(result, path),
            failures=sweep.failures(),
        )
        extra, lines = {}, []
        for flag, _, report in self.reports:
            if flag in self._asked_reports(args):
                key, value, more = report(result)
                extra[key] = value
                lines += more
        if args.json:
            print_json(
                {
                    "out": args.out,
                    "plot": args.plot,
                    "model": args.model,
                    "devices": jax.local_device_count(),
                    "axes": list(spec.axes),
                    "grid_shape": list(spec.shape),
                    "precision": args.precision,
                    "failed": sweep.failed,
                    **self.summary(result, spec),
                    **extra,
                }
            )
        else:
            print(
                f"wrote {args.out}: {self.line(result, spec)}"
                + (f"; figure {args.plot}" if args.plot else "")
            )
            for line in lines:
                print(line)
        return 0


def init_distributed() -> None:
    """Join a multi-process run when one is configured (see docs/explorer.md).

    `JAX_COORDINATOR_ADDRESS` (host:port of process 0), `JAX_NUM_PROCESSES` and
    `JAX_PROCESS_ID`, or `JAXPEND_DISTRIBUTED=1` on a cluster that JAX detects itself
    (SLURM, Open MPI, TPU pods). Nothing happens otherwise.
    """
    wanted = os.environ.get("JAXPEND_DISTRIBUTED", "").strip().lower() in ("1", "true", "yes")
    if not wanted and not os.environ.get("JAX_COORDINATOR_ADDRESS"):
        return
    import jax

    def number(name):
        text = os.environ.get(name)
        if text is None:
            return None
        try:
            return int(text)
        except ValueError:
            raise UsageError(f"{name} must be an integer, got {text!r}") from None

    if not jax.distributed.is_initialized():
        jax.distributed.initialize(
            num_processes=number("JAX_NUM_PROCESSES"), process_id=number("JAX_PROCESS_ID")
        )


def period_summary(period, rotating=None) -> str:
    """'P1: 310, P2: 200, none: 12' (and how many rotate)."""
    import numpy as np

    values, counts = np.unique(np.asarray(period), return_counts=True)
    parts = [f"{'none' if v == 0 else f'P{int(v)}'}: {int(c)}" for v, c in zip(values, counts)]
    text = ", ".join(parts)
    if rotating is not None:
        text += f"; rotating: {int(np.sum(rotating))}"
    return text


def _flags(names) -> str:
    return ", ".join("--" + n for n in names) or "none"


def _a_omega_plane_for_plot(spec, args):
    if args.plot is not None and sorted(spec.axes) != ["A", "omega"]:
        return (
            "range flags for exactly --A and --omega to draw the (A, omega) map (--plot), "
            f"got axes {_flags(spec.axes)}"
        )
    return None


def _plotter(module: str, function: str):
    """`plot(result, path)` calling `jaxpend.plot.<module>.<function>`, imported only
    when a figure is asked for (matplotlib is slow to import)."""

    def plot(result, path):
        import importlib

        getattr(importlib.import_module(f"..plot.{module}", __package__), function)(result, path)

    return plot


def basin_measures_report(labels):
    """(JSON key, the measures, text lines) of a label grid (`basin_measures`), for
    `--measures`."""
    from .._basins.measures import basin_measures

    m = basin_measures(labels)

    def number(value, digits=4):
        return "undefined" if value is None else f"{value:.{digits}g}"

    fractal = {True: "fractal", False: "smooth", None: "undecided"}[m["fractal"]]
    wada = m["wada"]
    lines = [
        f"basin entropy Sb = {number(m['basin_entropy'])}, boundary basin entropy Sbb = "
        f"{number(m['boundary_basin_entropy'])} (boxes of {m['box']} pixels; Sbb > ln 2 = "
        "0.693 implies a fractal boundary)",
        f"fractal test: {fractal}",
        f"uncertainty exponent alpha = {number(m['uncertainty_exponent'])}, boundary "
        f"dimension {number(m['boundary_dimension'])}",
        f"Wada (merging, r = {wada['r']} px): {'yes' if wada['wada'] else 'no'} "
        f"({wada['basins']} basins, merge fraction {number(wada['merge_fraction'])})",
    ]
    return "measures", m, lines


def _lyapunov_summary(result):
    if result.lambda_max is None:
        return {}
    return {"lambda_max": result.lambda_max, "chaotic_points": int((result.lambda_max > 0).sum())}


_COMMANDS = (
    SweepCommand(
        question=BIFURCATION,
        help="orbit diagram over one swept parameter (npz, png)",
        description="Stroboscopic samples after a transient for every value of one swept "
        "parameter (e.g. --A 1.3:1.5:2000, or --model duffing --gamma 0.2:0.65:2000), with "
        "the detected period and winding, and with --lyapunov the Lyapunov spectrum from the "
        "same integration. Writes the swept values by name, the samples per state component "
        "(n, samples), period, rotating, winding, status, the fixed parameters and, with "
        "--lyapunov, lambda_max (n,) and spectrum (n, k).",
        plot=_plotter("_orbit_diagram", "plot_orbit_diagram"),
        summary=lambda r, g: {
            "axis": next(iter(g.axes)),
            "samples": r.options["samples"],
            "transient": r.options["transient"],
            "period": r.period,
            "winding": r.winding,
            **_lyapunov_summary(r),
        },
        line=lambda r, g: (
            f"{r.state_names[0]} {r.samples[r.state_names[0]].shape} over "
            f"{next(iter(g.axes))}; {period_summary(r.period, r.rotating)}"
        ),
    ),
    SweepCommand(
        question=PERIOD_MAP,
        help="period and winding over two swept parameters (npz, png)",
        description="The detected period and winding over a plane of two swept parameters "
        "(e.g. --A 1:1.5:200 --omega 0.5:0.8:200), and with --lyapunov the Lyapunov spectrum "
        "from the same integration. Writes both axes by name, period, winding, rotating, "
        "status, a cycle point per state component and the fixed parameters.",
        plot=_plotter("_maps", "plot_period_map"),
        summary=lambda r, g: {"period": r.period, "winding": r.winding, **_lyapunov_summary(r)},
        line=lambda r, g: (
            f"period {r.period.shape} over ({', '.join(g.axes)}); "
            f"{period_summary(r.period, r.rotating)}"
        ),
    ),
    SweepCommand(
        question=BASINS,
        help="basins of attraction over initial states (npz, png)",
        description="Label every initial state of a grid of two initial-state components "
        "(e.g. --theta0 -3.14:3.14:400 --v0 -3:3:400 --A 1.35) by the attractor it settles "
        "on: its period, winding and stroboscopic cycle, matched across points up to phase. "
        "Writes both axes, label (0 = none found), period, winding, status, and per "
        "attractor its period, winding, cycle point and basin size.",
        plot=_plotter("_maps", "plot_basins"),
        summary=lambda r, g: {
            "attractors": r.describe(),
            "attractor_period": r.attractor_period,
            "attractor_winding": r.attractor_winding,
            "attractor_count": r.attractor_count,
        },
        line=lambda r, g: f"label {r.labels.shape}\n" + "\n".join("  " + s for s in r.describe()),
        reports=(
            (
                "--measures",
                "also the basin measures of the label grid: basin entropy Sb, Sbb, the "
                "fractal test, the uncertainty exponent, the Wada test (every label a "
                "basin, 0 included)",
                lambda result: basin_measures_report(result.labels),
            ),
        ),
    ),
    SweepCommand(
        question=LYAPUNOV_MAP,
        help="tangent-space Lyapunov exponents over a grid, e.g. (A, omega)",
        description="The Lyapunov spectrum of every point of a grid (typically --A a:b:n "
        "--omega c:d:m) in one batched, chunked, resumable pass of the sweep engine, with "
        "the stroboscopic period detected from the same integration. Writes an npz with "
        "the axes, lambda_max, lambda_2, spectrum, period and winding over the grid.",
        check=_a_omega_plane_for_plot,
        plot=_plotter("_lyapunov", "plot_lyapunov_map"),
        summary=lambda r, g: {
            "periods": r.options["periods"],
            "transient": r.options["transient"],
            "points": int(r.lambda_max.size),
            "chaotic_points": int((r.lambda_max > 0).sum()),
            "nan_points": int((~(r.lambda_max == r.lambda_max)).sum()),
        },
        line=lambda r, g: (
            f"lambda_max {r.lambda_max.shape}, {int((r.lambda_max > 0).sum())} "
            f"of {r.lambda_max.size} points with lambda_1 > 0"
        ),
        options=(("--keep-samples", "keep_samples", "also write the window's last samples"),),
    ),
)

COMMANDS = {command.name: command for command in _COMMANDS}
