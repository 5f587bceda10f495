"""`jaxpend orbits`: every periodic orbit up to --max-period at one parameter point."""

import numpy as np

from .._core.errors import ConvergenceError
from .._orbits.options import OrbitOptions, signature_defaults
from ._grid_spec import GridSpec
from ._model_flags import add_model_flags
from ._option_flags import add_option_flags, flag_values
from ._outputs import add_output_flags, check_out, print_json, with_command
from ._usage_error import UsageError

__all__ = ["add_parser", "run", "model_at", "require_float64_flag"]


_HELP = "periodic orbits by Newton's method on the stroboscopic map, with multipliers"
# argparse folds the white space of a description, so it is written as the prose it is.
_DESCRIPTION = """Every periodic orbit of period 1..--max-period that Newton's method on the
stroboscopic map P^p finds from a grid of seeds over the state space and the attractors they
reach, at one parameter point: its minimal period, winding, state at t = 0, Floquet
multipliers (eigenvalues of D P^p, by autodiff through the integrator) and stability
(docs/orbits.md). Float64 only."""


def add_parser(subparsers, model_name):
    from ..models._catalog import model_info

    parser = subparsers.add_parser("orbits", help=_HELP, description=_DESCRIPTION)
    add_model_flags(parser, model_name, exclude=model_info(model_name).initial_state_names)
    add_option_flags(
        parser,
        ["max_period", "seeds", "transient", "max_iter", "tol"],
        signature_defaults("search", "find_orbits"),
        record=OrbitOptions,
    )
    add_option_flags(parser, ["steps_per_period"])
    add_output_flags(
        parser,
        out_help="output: period, winding, state, multipliers (complex), stable; .npz, .nc or "
        ".zarr",
    )
    parser.set_defaults(func=run)


def require_float64_flag(args, command: str) -> None:
    if args.precision != "float64":
        raise UsageError(
            f"--precision {args.precision}: must be float64 for jaxpend {command} (Newton's "
            "method on the stroboscopic map resolves nothing in float32)"
        )


def model_at(args, spec: GridSpec, **override):
    """The model of `--model` with the flags' single values (and `override`), and its
    initial state from the initial-state flags (imports JAX)."""
    from ..models._catalog import model_class

    info = spec.info
    defaults = info.defaults()
    values = {name: spec.fixed.get(name, defaults[name]) for name in info.names}
    values.update(override)
    model = model_class(args.model)(**{name: values[name] for name in info.parameters})
    y0 = np.array([values[name] for name in info.initial_state_names], float)
    return model, y0


def run(args) -> int:
    spec = GridSpec(args)
    if spec.axes:
        name, values = next(iter(spec.axes.items()))
        raise UsageError(
            f"--{name}: one value is allowed per flag in jaxpend orbits, got {values.size} "
            "(to follow orbits over a range use jaxpend continue)"
        )
    require_float64_flag(args, "orbits")
    if args.out is not None:
        check_out(args.out)
    from .._engine.result_files import write_result
    from .._orbits.search import find_orbits

    model, _ = model_at(args, spec)
    search = find_orbits(
        model,
        args.max_period,
        **flag_values(args, ("seeds", "transient", "tol", "max_iter", "steps_per_period")),
    )
    if args.out is not None:
        write_result(args.out, with_command(search.arrays(), args))
    if args.json:
        summary = search.to_json()
        summary["complete"] = search.complete
        print_json(summary)
    else:
        _print_table(search, spec.info.state_names)
    if not search.complete:  # nothing was found: a failed search, not a partial one
        raise ConvergenceError(search.message)
    return 0


def _print_table(search, state_names):
    print(search.message)
    header = ["period", "winding", *state_names, "|mu| (largest first)", "stable"]
    print("  ".join(header))
    for orbit in search.orbits:
        winding = ",".join(str(w) for w in orbit.winding) or "-"
        state = "  ".join(f"{x:+.10f}" for x in orbit.state)
        moduli = " ".join(f"{abs(m):.6g}" for m in orbit.multipliers)
        print(
            f"{orbit.period:6d}  {winding:>7}  {state}  {moduli}  {'yes' if orbit.stable else 'no'}"
        )
