"""A basin grid with its attractors identified: `jaxpend attractors` (members stop when
they are home) against today's fixed-transient `jaxpend basins`, whole processes, side
by side, and the labels compared point by point.

The paper's pendulum at A = 1.35 (two rotating period-1 attractors), theta0 in
[-3.14, 3.14], v0 in [-3, 3], N x N initial states (default 512). Both commands run as
the user runs them (`python -m jaxpend ...`, one CPU device per core, the compile cache
on), in turns, each once cold (an empty compile cache) and `--repeats` times warm; the
times are whole processes (import, compile or cache load, integration, npz). The labels
are compared where both settle: `basins`' label > 0 (a periodic attractor after 300 +
200 periods) and ours > 0; each of our attractors is matched to `basins`' by its cycle
point (within 1e-3). Each run waits (up to 2 minutes) for the load average to fall to
1.5, its own previous run included (`_common.wait_for_quiet`); the load average then is
recorded beside the time, and a time taken above 1.5 on 2 cores is provisional.

    python benchmarks/attractors_basins.py            # 512 x 512 (basins: minutes)
    python benchmarks/attractors_basins.py --n 128 --repeats 1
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
RESULTS = os.path.join(HERE, "results")
ROOT = os.path.dirname(HERE)


def command(name, n, out):
    grid = ["--theta0", f"-3.14:3.14:{n}", "--v0", f"-3:3:{n}", "--A", "1.35"]
    return [sys.executable, "-m", "jaxpend", name, *grid, "--out", out, "--quiet"]


def timed(argv, env):
    load = C.wait_for_quiet()
    start = time.perf_counter()
    done = subprocess.run(argv, env=env, capture_output=True, text=True, cwd=ROOT)
    seconds = time.perf_counter() - start
    if done.returncode:
        raise SystemExit(f"{' '.join(argv)} failed:\n{done.stderr[-2000:]}")
    return {"seconds": seconds, "load_before": load, "load_after": os.getloadavg()[0]}


def compare(basins_npz, attractors_npz):
    """Label agreement where both settle (module docstring)."""
    b, a = np.load(basins_npz), np.load(attractors_npz)
    ours = a["label"]
    theirs = b["label"]
    mapped = np.zeros_like(ours)
    matched = {}
    for k, point in enumerate(a["attractor_point"]):
        d = np.maximum(
            np.abs(np.mod(b["attractor_theta"] - point[0] + np.pi, 2 * np.pi) - np.pi),
            np.abs(b["attractor_v"] - point[1]),
        )
        same = (b["attractor_period"] == a["attractor_period"][k]) & (d <= 1e-3)
        if same.any():
            label = int(np.argmax(same)) + 1
            matched[int(a["attractor_id"][k])] = label
            mapped[ours == a["attractor_id"][k]] = label
        else:
            mapped[ours == a["attractor_id"][k]] = -99  # no counterpart
    both = (theirs > 0) & (ours > 0)
    return {
        "points": int(ours.size),
        "both_settled": int(both.sum()),
        "mismatches": int(np.sum(both & (mapped != theirs))),
        "basins_none": int(np.sum(theirs == 0)),
        "attractors_unsettled": int(np.sum(ours == 0)),
        "attractors_diverged": int(np.sum(ours == -1)),
        "matched": matched,
        "mean_periods_per_member": float(np.mean(a["periods_run"])),
        "fixed_periods_per_member": 500,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=512, help="grid side (default 512)")
    parser.add_argument("--repeats", type=int, default=2, help="warm runs of each (2)")
    args = parser.parse_args()
    work = tempfile.mkdtemp(prefix="jaxpend-bench-")
    env = dict(os.environ, JAXPEND_CACHE_DIR=os.path.join(work, "cache"))
    env.pop("JAX_PLATFORMS", None)
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    outs = {name: os.path.join(work, f"{name}.npz") for name in ("basins", "attractors")}
    runs = {name: [] for name in outs}
    try:
        for repeat in range(args.repeats + 1):
            for name in ("attractors", "basins"):
                record = timed(command(name, args.n, outs[name]), env)
                record["cold"] = repeat == 0
                runs[name].append(record)
                print(
                    f"{name:10s} {'cold' if repeat == 0 else 'warm'} "
                    f"{record['seconds']:8.1f} s  load {record['load_before']:.2f}",
                    flush=True,
                )
        labels = compare(outs["basins"], outs["attractors"])
    finally:
        shutil.rmtree(work, ignore_errors=True)

    def best(name, cold):
        times = [r["seconds"] for r in runs[name] if r["cold"] == cold]
        return float(np.median(times)) if times else float("nan")

    summary = {
        "n": args.n,
        "runs": runs,
        "labels": labels,
        "cold_ratio": best("basins", True) / best("attractors", True),
        "warm_ratio": best("basins", False) / best("attractors", False),
        "cpu_count": os.cpu_count(),
    }
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, "attractors_basins.json"), "w") as f:
        json.dump(summary, f, indent=2)
    loads = [r["load_before"] for rs in runs.values() for r in rs]
    lines = [
        f"# Basins with attractors identified: {args.n} x {args.n}, pendulum A = 1.35",
        "",
        "| command | cold (s) | warm median (s) | load averages |",
        "|---|---|---|---|",
    ]
    for name in ("basins", "attractors"):
        lines.append(
            f"| jaxpend {name} | {best(name, True):.1f} | {best(name, False):.1f} | "
            + ", ".join(f"{r['load_before']:.2f}" for r in runs[name])
            + " |"
        )
    lines += [
        "",
        f"Ratio basins / attractors: cold {summary['cold_ratio']:.1f}x, warm "
        f"{summary['warm_ratio']:.1f}x"
        + (" (provisional: load > 1.5)" if max(loads) > 1.5 else ""),
        "",
        f"Labels: {labels['both_settled']} points settled in both, "
        f"{labels['mismatches']} differ; basins found no period at {labels['basins_none']}, "
        f"attractors left {labels['attractors_unsettled']} unsettled; members ran "
        f"{labels['mean_periods_per_member']:.1f} periods on average (basins: 500).",
    ]
    with open(os.path.join(RESULTS, "attractors_basins.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
