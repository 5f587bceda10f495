"""Run every benchmark (what `make bench` runs) and collect the tables.

Writes `benchmarks/results/<name>.md` (+ `.json`, plots) for each script and
`benchmarks/results/summary.md` with the headline ratios. `--quick` runs small sizes;
`--only trajectories,layout` a subset. Each script also runs on its own.
"""

import argparse
import importlib
import os
import sys
import time
import traceback

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _common as C  # noqa: E402

ORDER = ["trajectories", "solver_choice", "layout", "bifurcation", "lyapunov", "scaling"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes")
    parser.add_argument("--only", default=",".join(ORDER), help="comma list of benchmarks")
    args = parser.parse_args(argv)
    names = [n.strip() for n in args.only.split(",") if n.strip()]
    unknown = set(names) - set(ORDER)
    if unknown:
        parser.error(f"unknown benchmark(s) {sorted(unknown)}; allowed: {', '.join(ORDER)}")
    failed = []
    header = f"# Benchmark summary\n\n{C.machine_header(C.machine_info())}\n"
    # `--only` re-runs some benchmarks: the others keep their lines from the last run.
    lines = _previous_summary_lines()
    for name in names:
        start = time.perf_counter()
        print(f"== {name}", flush=True)
        try:
            report = importlib.import_module(name).benchmark(quick=args.quick)
        except Exception:
            traceback.print_exc()
            failed.append(name)
            continue
        took = time.perf_counter() - start
        lines[name] = f"- [{name}]({name}.md): {took:.0f} s"
        print(report["markdown"], flush=True)
    C.write_result("summary", "\n".join([header, *(lines[n] for n in ORDER if n in lines)]))
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


def _previous_summary_lines() -> dict:
    path = os.path.join(C.RESULTS, "summary.md")
    if not os.path.exists(path):
        return {}
    with open(path) as f:
        rows = [line.rstrip() for line in f if line.startswith("- [")]
    return {row[3 : row.index("]")]: row for row in rows}


if __name__ == "__main__":
    sys.exit(main())
