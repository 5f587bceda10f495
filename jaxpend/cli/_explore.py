"""`jaxpend explore`: the interactive explorer in the browser (docs/explore.md)."""

import argparse

from ._usage_error import UsageError


def add_parser(subparsers, model_name=None):
    parser = subparsers.add_parser(
        "explore",
        help="interactive explorer in the browser (needs the explore extra)",
        description="Start a local web server with the interactive explorer: orbit "
        "diagrams and two-parameter maps of every model, recomputed when you zoom, and "
        "the orbit of any point you click. Prints its URL; Ctrl-C stops it. Needs "
        "pip install 'jaxpend[explore]' (plotly, whose plotly.js the page uses offline).",
    )
    parser.add_argument(
        "--port", type=_port, default=8050, help="TCP port (default 8050; 0: any free port)"
    )
    parser.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to bind (default 127.0.0.1: this machine only; any other address "
        "lets other machines compute on this one)",
    )
    parser.add_argument("--open", action="store_true", help="open the page in a browser")
    parser.add_argument("--log", action="store_true", help="print every request")
    parser.set_defaults(func=run)


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer in 0..65535, got {text!r}") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"must be an integer in 0..65535, got {port}")
    return port


def run(args) -> int:
    try:
        import plotly  # noqa: F401
    except ImportError:
        raise UsageError(
            "the explorer needs plotly: pip install 'jaxpend[explore]' (or make explore)"
        ) from None
    from ..explore import serve

    try:
        serve(args.host, args.port, open_browser=args.open, quiet=not args.log)
    except OSError as error:
        raise UsageError(f"cannot serve on {args.host}:{args.port}: {error.strerror}") from None
    return 0
