"""`--force` and the run-time bound checked before any work."""

from .._core.errors import InputError
from ._usage_error import UsageError

__all__ = ["add_force_flag", "check_run_time"]


def add_force_flag(parser) -> None:
    """`--force`: run even when the run-time bound says it would take over a year."""
    parser.add_argument(
        "--force",
        action="store_true",
        help="run even when the estimated time is beyond a year (see docs/robustness.md)",
    )


def check_run_time(args, *, members, periods, steps_per_period, companions=0, flags="--periods"):
    """Refuse, before any work, a run no hardware could finish within a year (unless
    `--force`), naming the bound and the flags to shrink (`jaxpend._core.run_time`)."""
    from .._core.run_time import check_run_time as check

    try:
        check(
            members=members,
            periods=periods,
            steps_per_period=steps_per_period,
            companions=companions,
            force=getattr(args, "force", False),
            advice=f"ask for less ({flags}), or pass --force to run it anyway",
        )
    except InputError as error:
        raise UsageError(str(error)) from None
