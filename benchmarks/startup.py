"""Question: how long does a user wait for the command line, and is a whole
`jaxpend simulate` of 20000 trajectories >= 100x faster than scipy odeint's paper call?

Measured as a user runs it, each a fresh process, median of `--repeats`:

- `jaxpend --help`, `jaxpend bifurcation --model duffing --help`, and an argument error
  (`jaxpend bifurcation --A 1.3`, exit 2): none of them should import JAX;
- `jaxpend simulate --A 1.3:1.4:N --n-save 201 --out ...` (default method, Dopri8 with
  32 steps per drive period) with a warm compile cache (one run first fills it), its
  error at t = 200 against scipy DOP853 (rtol 1e-13) on 6 members;
- scipy odeint as the paper calls it (t = linspace(0, 200, 20000)) on `--subset`
  trajectories, one pass after each round of timed simulate processes (the same load
  on both), median per trajectory, scaled to N, with its error the same way.

The trees take turns (round-robin) so that the machine's changing load falls on each.

`--base DIR` runs the jaxpend rows with another source tree too (before/after).
Run: `.venv/bin/python benchmarks/startup.py [--n 20000] [--repeats 5] [--base DIR]`.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.integrate import odeint, solve_ivp


def _rhs(t, y, a):
    return [y[1], -np.sin(y[0]) - 0.5 * y[1] + a * np.sin(2.0 / 3.0 * t)]


def _reference(a):
    sol = solve_ivp(_rhs, (0, 200), [0.5, 0.0], method="DOP853", rtol=1e-13, atol=1e-13, args=(a,))
    return sol.y[:, -1]


_REPOSITORY = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _in_tree(tree):
    """Keyword arguments that run a subprocess on `tree`'s jaxpend (None: this one).

    The working directory matters as much as PYTHONPATH: `python -m` puts it first on
    sys.path, ahead of PYTHONPATH."""
    tree = tree or _REPOSITORY
    return dict(env=dict(os.environ, PYTHONPATH=tree), cwd=tree)


def _process_seconds(command, expected, tree):
    """Wall time of one fresh process, which must exit with `expected` (a failed run is
    often the fastest, and must never be timed as a result)."""
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, timeout=600, **_in_tree(tree))
    seconds = time.perf_counter() - start
    if done.returncode != expected:
        raise SystemExit(
            f"{' '.join(command[2:])} exited {done.returncode}, not {expected}: "
            f"{done.stderr.decode(errors='replace').strip()[-500:]}"
        )
    return seconds


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--subset", type=int, default=40)
    parser.add_argument("--base", default=None, help="another jaxpend source tree")
    args = parser.parse_args()
    jaxpend = [sys.executable, "-m", "jaxpend"]
    trees = {"this": None}
    if args.base:
        trees["base"] = os.path.abspath(args.base)
    scratch = tempfile.mkdtemp()
    outs = {name: os.path.join(scratch, f"{name}.npz") for name in trees}
    simulate_label = f"simulate N={args.n}, warm cache"

    def commands(name):  # label: (command, its exit status)
        simulate = ["simulate", "--A", f"1.3:1.4:{args.n}", "--n-save", "201"]
        return {
            "jaxpend --help": ([*jaxpend, "--help"], 0),
            "bifurcation --model duffing --help": (
                [*jaxpend, "bifurcation", "--model", "duffing", "--help"],
                0,
            ),
            "argument error (exit 2)": ([*jaxpend, "bifurcation", "--A", "1.3"], 2),
            simulate_label: ([*jaxpend, *simulate, "--out", outs[name]], 0),
        }

    subset = np.linspace(1.3, 1.4, args.n)[
        np.linspace(0, args.n - 1, args.subset).round().astype(int)
    ]
    grid = np.linspace(0, 200, 20000)
    passes, finals = [], []

    def odeint_pass():
        start = time.perf_counter()
        finals[:] = [
            odeint(lambda y, t, a: _rhs(t, y, a), [0.5, 0.0], grid, args=(a,))[-1] for a in subset
        ]
        passes.append((time.perf_counter() - start) / len(subset))

    for name, tree in trees.items():
        # Each tree's sources as bytecode, as a user's Python keeps them after a first
        # run: this machine sets PYTHONDONTWRITEBYTECODE=1, under which every process
        # would compile jaxpend's modules again (about 20 ms).
        package = os.path.join(tree or _REPOSITORY, "jaxpend")
        subprocess.run([sys.executable, "-m", "compileall", "-q", package], check=True)
        _process_seconds(commands(name)[simulate_label][0], 0, tree)  # fills the caches
    # Round-robin: each repeat runs every tree once, then (after simulate) one odeint
    # pass, so that this shared machine's changing load falls on all of them alike.
    times = {f"{name}: {label}": [] for name in trees for label in commands(name)}
    for label in commands("this"):
        for _ in range(args.repeats):
            for name, tree in trees.items():
                command, expected = commands(name)[label]
                times[f"{name}: {label}"].append(_process_seconds(command, expected, tree))
            if label == simulate_label:
                odeint_pass()
    errors = {}
    for name in trees:
        with np.load(outs[name]) as data:  # the last timed run's result
            A, ys = data["A"], data["ys"]
        check = np.linspace(0, args.n - 1, 6).round().astype(int)
        errors[name] = max(np.max(np.abs(ys[i, -1] - _reference(A[i]))) for i in check)
    per = statistics.median(passes)
    od_error = max(np.max(np.abs(f - _reference(a))) for f, a in zip(finals, subset))
    odeint_total = per * args.n
    print(f"{'what':<52} {'median, s':>10}")
    for label, values in times.items():
        print(f"{label:<52} {statistics.median(values):>10.3f}")
    print(
        f"scipy odeint, paper's call: {1e3 * per:.2f} ms per trajectory x {args.n} = "
        f"{odeint_total:.1f} s (error at t = 200: {od_error:.1e})"
    )
    for name in trees:
        whole = statistics.median(times[f"{name}: {simulate_label}"])
        print(
            f"{name}: whole-process simulate {whole:.2f} s (error {errors[name]:.1e}): "
            f"{odeint_total / whole:.0f}x odeint"
        )
    if "base" in trees:
        ratio = statistics.median(times[f"this: {simulate_label}"]) / statistics.median(
            times[f"base: {simulate_label}"]
        )
        print(f"this / base, whole-process simulate: {ratio:.3f}")
    print(json.dumps(times | {"odeint_per_s": passes}))


if __name__ == "__main__":
    main()
