"""Where `make test`'s time goes: per test module, its seconds and how many of them are
JAX's tracing and lowering and XLA's compilation, and the programs that cost the most.

    .venv/bin/python benchmarks/suite_compiles.py            # the whole suite, as make test
    .venv/bin/python benchmarks/suite_compiles.py tests/test_sweep.py -n 0

Runs pytest (by default `-n 2`, as `make test`) with the plugin `_suite_probe.py`, on a
fresh compilation cache as every session has (tests/conftest.py), and prints the table
to stdout and to results/suite_compiles.md. Most of the suite's time is compiling, and a
program is keyed on everything static in it (model, solver, steps, shapes, loop counts,
device count): two tests that differ only in a setting their claim does not need
compile twice, where the same settings would compile once for the session
(tests/helpers.py, `SHORT_SWEEP`). Quiet machine only: the seconds are CPU-bound.
"""

import collections
import glob
import json
import os
import subprocess
import sys
import tempfile
import time

from _common import RESULTS, machine_info

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def main(argv):
    arguments = argv or ["-n", "2"]
    probe = tempfile.mkdtemp(prefix="jaxpend-suite-probe-")
    env = dict(
        os.environ,
        JAXPEND_SUITE_PROBE=probe,
        PYTHONPATH=os.pathsep.join([HERE, os.environ.get("PYTHONPATH", "")]),
    )
    env.pop("JAXPEND_TEST_XLA_CACHE", None)  # a fresh cache, as a fresh clone's run
    started = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "_suite_probe", *arguments],
        cwd=ROOT,
        env=env,
    )
    wall = time.perf_counter() - started
    modules = collections.defaultdict(collections.Counter)
    programs = collections.defaultdict(lambda: [0.0, 0])
    for path in glob.glob(os.path.join(probe, "*.json")):
        with open(path) as file:
            record = json.load(file)
        for test, seconds in record["per_test"].items():
            modules[test.split("::")[0]].update(seconds)
        for _, name, seconds in record["programs"]:
            programs[name][0] += seconds
            programs[name][1] += 1
    lines = [
        "# Where the test suite's time goes",
        "",
        f"`pytest {' '.join(arguments)}`: exit {done.returncode}, {wall:.0f} s wall "
        f"({machine_info()['cpu']}, load {os.getloadavg()[0]:.2f} at the end).",
        "",
        "| module | s in its tests | trace | lower | compile |",
        "|---|---|---|---|---|",
    ]
    total = collections.Counter()
    for module, seconds in sorted(modules.items(), key=lambda item: -item[1]["wall"]):
        total.update(seconds)
        lines.append(_row(module, seconds))
    lines += [_row("**all**", total), "", "| program | compile s | compiles |", "|---|---|---|"]
    for name, (seconds, count) in sorted(programs.items(), key=lambda item: -item[1][0])[:25]:
        lines.append(f"| `{name}` | {seconds:.1f} | {count} |")
    text = "\n".join(lines) + "\n"
    print(text)
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, "suite_compiles.md"), "w") as file:
        file.write(text)
    return done.returncode


def _row(module, seconds):
    return (
        f"| {module} | {seconds['wall']:.1f} | {seconds['jaxpr_trace_duration']:.1f} "
        f"| {seconds['jaxpr_to_mlir_module_duration']:.1f} "
        f"| {seconds['backend_compile_duration']:.1f} |"
    )


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
