"""Basin fractions over a parameter with attractors matched (global continuation): 10^4
random initial states at each of 100 parameter values, one whole process of
`jaxpend attractors`.

The double-well Duffing oscillator x'' + 0.15 x' - x + x^3 = gamma cos t (Attractors.jl's
test system), gamma in [0.1, 0.4] (100 values), initial states uniform in [-2.2, 2.2]^2
(the same 10^4 at every value), attractors matched by the Hausdorff distance of their
section points with threshold 0.3. Through the range: two in-well period-1 orbits and
a few small subharmonic ones; at gamma ~ 0.25 the tipping point where the in-well
orbits die and a cross-well orbit and chaos take over; a large period-1 orbit above.

The command is timed as a whole process (import, compile, the continuation, the npz
and the figure), once with an empty compile cache and `--repeats` times warm, with the
load average beside each time, taken after waiting (up to 2 minutes) for it to fall to
1.5 (`_common.wait_for_quiet`); above 1.5 on 2 cores the time is provisional.

    python benchmarks/attractors_continuation.py [--samples 10000] [--values 100]
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

import _common as C
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
RESULTS = os.path.join(HERE, "results")


def command(samples, values, out, plot):
    return [
        sys.executable, "-m", "jaxpend", "attractors", "--model", "duffing",
        "--delta", "0.15", "--alpha", "-1", "--beta", "1", "--omega", "1",
        "--gamma", f"0.1:0.4:{values}", "--x0", "-2.2:2.2", "--v0", "-2.2:2.2",
        "--samples", str(samples), "--threshold", "0.3", "--quiet", "--json",
        "--out", out, "--plot", plot,
    ]  # fmt: skip


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=10000)
    parser.add_argument("--values", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=1, help="warm runs (1)")
    parser.add_argument("--figure", default=None, help="keep the figure at this path")
    args = parser.parse_args()
    work = tempfile.mkdtemp(prefix="jaxpend-bench-")
    env = dict(os.environ, JAXPEND_CACHE_DIR=os.path.join(work, "cache"))
    env.pop("JAX_PLATFORMS", None)
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    out, plot = os.path.join(work, "c.npz"), os.path.join(work, "c.png")
    runs = []
    try:
        for repeat in range(args.repeats + 1):
            load = C.wait_for_quiet()
            start = time.perf_counter()
            done = subprocess.run(
                command(args.samples, args.values, out, plot),
                env=env, capture_output=True, text=True, cwd=ROOT,
            )  # fmt: skip
            seconds = time.perf_counter() - start
            if done.returncode:
                raise SystemExit(done.stderr[-3000:])
            summary = json.loads(done.stdout)
            runs.append(
                {"seconds": seconds, "cold": repeat == 0, "load_before": load,
                 "load_after": os.getloadavg()[0], "cost": summary["cost"]}
            )  # fmt: skip
            print(f"{'cold' if repeat == 0 else 'warm'} {seconds:.1f} s, load {load:.2f}",
                  flush=True)  # fmt: skip
        if args.figure:
            shutil.copy(plot, args.figure)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    entries = summary["continuation"]
    counts = [len(e["attractors"]) for e in entries]
    unsettled = [e["unsettled"] for e in entries]
    result = {
        "samples": args.samples,
        "values": args.values,
        "runs": runs,
        "attractors_per_value": counts,
        "distinct_ids": len(summary["attractor_ids"]),
        "events": summary["events"],
        "max_unsettled": float(np.max(unsettled)),
        "members": args.samples * args.values,
        "cpu_count": os.cpu_count(),
    }
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, "attractors_continuation.json"), "w") as f:
        json.dump(result, f, indent=2)
    cold = [r for r in runs if r["cold"]][0]
    warm = [r["seconds"] for r in runs if not r["cold"]]
    loads = [r["load_before"] for r in runs]
    cost = cold["cost"]
    lines = [
        f"# Continuation: {args.samples} random states x {args.values} values of gamma "
        "(double-well Duffing)",
        "",
        f"Whole process: cold {cold['seconds']:.1f} s"
        + (f", warm {np.median(warm):.1f} s" if warm else "")
        + f" (load averages {', '.join(f'{x:.2f}' for x in loads)}"
        + ("; provisional, load > 1.5" if max(loads) > 1.5 else "")
        + f"); {os.cpu_count()} CPU cores.",
        "",
        f"{result['members']} members ran {cost['member_periods']} periods "
        f"({cost['member_periods'] / result['members']:.1f} each on average; slots "
        f"{cost['slot_periods']}), in {cost['segments']} segments; "
        f"{result['distinct_ids']} distinct attractors over the range, "
        f"{min(counts)}-{max(counts)} per value, {len(result['events'])} events; "
        f"largest unsettled share {result['max_unsettled']:.4f}.",
    ]
    with open(os.path.join(RESULTS, "attractors_continuation.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
