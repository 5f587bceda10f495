"""`jaxpend paper`: every figure of the paper as PNG, and a summary.json."""

from ._grid_spec import GridSpec
from ._model_flags import add_model_flags
from ._option_flags import positive_int
from ._outputs import add_output_flags, check_writable, print_json
from ._usage_error import UsageError

# The amplitudes are the paper's (1, 1.35, 1.45, 1.47, 1.5): no --A.
_NAMES = ("g", "L", "beta", "omega", "theta0", "v0")


def add_parser(subparsers, model_name="pendulum"):
    parser = subparsers.add_parser(
        "paper",
        help="reproduce the paper's figures (PNG) and summary.json",
        description="Reproduce every figure of the paper: the spring oscillator, the "
        "pendulum at A = 1, the phase portraits at A = 1.35, 1.45, 1.47, 1.5, the "
        "two-trajectory Lyapunov estimate, and the Poincare section at A = 1.5. Writes "
        "PNGs and summary.json (oscillator period, paper_lyapunov, periods) into --out.",
    )
    # The paper is about the pendulum alone.
    add_model_flags(parser, "pendulum", exclude=("A",), choose=False)
    parser.add_argument(
        "--transient",
        type=positive_int("--transient"),
        default=100,
        help="drive periods discarded before portraits and sections "
        "(default 100: the period-4 orbit at A = 1.47 needs 67)",
    )
    parser.add_argument(
        "--samples",
        type=positive_int("--samples", 128),
        default=5000,
        help="stroboscopic samples per amplitude (Poincare points, default 5000)",
    )
    add_output_flags(parser, out_default="figures", out_help="output directory (default figures)")
    parser.set_defaults(func=run)


def run(args) -> int:
    check_writable(args.out, directory=True)
    spec = GridSpec(args, names=_NAMES)
    if spec.axes:
        name = next(iter(spec.axes))
        raise UsageError(
            f"--{name}: paper takes one value per parameter, got {len(spec.axes[name])} values"
        )
    from ..plot._paper import reproduce_paper

    options = {name: float(spec.values_of(name)[0]) for name in _NAMES}
    summary = reproduce_paper(
        args.out,
        transient=args.transient,
        samples=args.samples,
        precision=args.precision,
        **options,
    )
    if args.json:
        print_json({"out": args.out, **summary})
    else:
        periods = ", ".join(f"A={a}: {p}" for a, p in summary["periods"].items())
        print(f"wrote {len(summary['figures'])} figures and summary.json to {args.out}")
        print(
            f"oscillator period {summary['oscillator_period']:.5f} s; "
            f"paper_lyapunov {summary['paper_lyapunov']}; periods {periods}"
        )
    return 0
