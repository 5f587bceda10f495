"""jaxpend's `find_attractors` against pybasin on pybasin's own case studies, side by
side on this machine: the forced Duffing oscillator x'' + 0.08 x' + x^3 = 0.2 cos t
(five attractors) and the torque pendulum theta'' + 0.1 theta' + sin theta = 0.5 (a
fixed point and a rotating limit cycle), each with pybasin's settings (N = 10000
uniform random initial states in its box; pybasin: JaxSolver Dopri5, rtol 1e-8,
atol 1e-6, t in [0, 1000], features after t = 900 or 950, 1-NN on its templates).

Each run is a whole process (imports, compiles, integration, classification), pybasin
first, then jaxpend, `--repeats` times; pybasin's solution cache is off. jaxpend runs
twice each time: cold (it compiles) and warm, with the persistent compile cache its
command line keeps (an empty folder of its own first); the ratio is given for both.
Each run first waits (up to 2 minutes) for the load average to fall to 1.5, the
previous run included (`_common.wait_for_quiet`); the load then is recorded beside it.
Fractions are compared per attractor (matched through pybasin's template initial
states, which jaxpend also follows) by z = (f_jaxpend - f_pybasin) / sqrt(SE_1^2 +
SE_2^2), the two estimates being independent samples: jaxpend's N seeded states (the
same in every run), and pybasin's runs pooled (each draws N states of its own, and one
run's fractions moved by up to 3 of their standard errors from the others' on
2026-12-18, so a comparison with a single run says little). bSTAB's ground truth
(MATLAB, N = 4000, pybasin's tests/integration/*.json) is printed beside them.

pybasin needs Python >= 3.12 with pybasin, torch and jax (`--pybasin-python`, default
/work/pybasin-venv/bin/python; see benchmarks/README.md for the install).

    python benchmarks/attractors_pybasin.py [--cases duffing pendulum] [--n 10000]
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile

import _common as C
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
RESULTS = os.path.join(HERE, "results")

# bSTAB's fractions (N = 4000), pybasin tests/integration/{duffing,pendulum}/*.json.
BSTAB = {
    "duffing": {"y1": 0.1955, "y2": 0.4945, "y3": 0.0275, "y4": 0.02625, "y5": 0.25625},
    "pendulum": {"FP": 0.1505, "LC": 0.8495},
}


def _run(argv, env=None):
    load = C.wait_for_quiet()
    done = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=ROOT)
    if done.returncode:
        raise SystemExit(f"{' '.join(argv)} failed:\n{done.stderr[-3000:]}")
    record = json.loads(done.stdout.strip().splitlines()[-1])
    record["load_before"] = load
    record["load_after"] = os.getloadavg()[0]
    return record


def _compare(case, ours, theirs):
    """Rows of fractions and z. `theirs`: pybasin's runs, pooled (each draws its own
    random states, so R runs are one sample of R N); jaxpend's runs are seeded, the
    same states every time, so one of them is its sample."""
    rows = []
    n_ours, n_theirs = ours["n"], sum(run["n"] for run in theirs)
    by_id = {a["id"]: a for a in ours["attractors"]}
    for label, reference in BSTAB[case].items():
        f_theirs = sum(run["fractions"].get(label, 0.0) * run["n"] for run in theirs) / n_theirs
        ident = ours["template_ids"].get(label)
        f_ours = by_id[ident]["fraction"] if ident in by_id else float("nan")
        se = np.hypot(
            np.sqrt(f_ours * (1 - f_ours) / n_ours), np.sqrt(f_theirs * (1 - f_theirs) / n_theirs)
        )
        rows.append(
            {
                "label": label,
                "jaxpend": f_ours,
                "pybasin": f_theirs,
                "bstab": reference,
                "z": float((f_ours - f_theirs) / se) if se > 0 else float("nan"),
                "kind": by_id[ident]["kind"] if ident in by_id else None,
                "period": by_id[ident]["period"] if ident in by_id else None,
            }
        )
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", default=["duffing", "pendulum"])
    parser.add_argument("--n", type=int, default=10000)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--pybasin-python", default="/work/pybasin-venv/bin/python")
    args = parser.parse_args()
    env = dict(os.environ)
    env.pop("JAX_PLATFORMS", None)
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    out, lines = {}, []
    for case in args.cases:
        runs = {"pybasin": [], "jaxpend": [], "jaxpend_warm": []}
        for _ in range(args.repeats):
            runs["pybasin"].append(
                _run([args.pybasin_python, os.path.join(HERE, "_pybasin_cases.py"), case,
                      str(args.n)])
            )  # fmt: skip
            cache = tempfile.mkdtemp(prefix="jaxpend-cache-")
            try:
                for name in ("jaxpend", "jaxpend_warm"):
                    runs[name].append(
                        _run([sys.executable, os.path.join(HERE, "_jaxpend_cases.py"), case,
                              str(args.n), cache], env)
                    )  # fmt: skip
            finally:
                shutil.rmtree(cache, ignore_errors=True)
            print(
                f"{case}: pybasin {runs['pybasin'][-1]['seconds']:.1f} s "
                f"(load {runs['pybasin'][-1]['load_before']:.2f}), jaxpend "
                f"{runs['jaxpend'][-1]['seconds']:.1f} s cold, "
                f"{runs['jaxpend_warm'][-1]['seconds']:.1f} s warm "
                f"(load {runs['jaxpend'][-1]['load_before']:.2f})",
                flush=True,
            )
        seconds = {k: float(np.median([r["seconds"] for r in v])) for k, v in runs.items()}
        rows = _compare(case, runs["jaxpend"][-1], runs["pybasin"])
        out[case] = {"runs": runs, "seconds": seconds, "fractions": rows,
                     "ratio": seconds["pybasin"] / seconds["jaxpend"],
                     "ratio_warm": seconds["pybasin"] / seconds["jaxpend_warm"]}  # fmt: skip
        loads = [r["load_before"] for v in runs.values() for r in v]
        lines += [
            f"## {case} (N = {args.n})",
            "",
            f"Whole process: pybasin {seconds['pybasin']:.1f} s; jaxpend "
            f"{seconds['jaxpend']:.1f} s cold: **{out[case]['ratio']:.1f}x**, "
            f"{seconds['jaxpend_warm']:.1f} s with its compile cache: "
            f"**{out[case]['ratio_warm']:.1f}x** (load averages "
            + ", ".join(f"{x:.2f}" for x in loads)
            + ("; provisional, load > 1.5" if max(loads) > 1.5 else "")
            + ")",
            "",
            f"| attractor | jaxpend | pybasin ({len(runs['pybasin'])} runs pooled) | z | "
            "bSTAB (N = 4000) | jaxpend's kind |",
            "|---|---|---|---|---|---|",
        ]
        for r in rows:
            kind = f"{r['kind']}" + (f", P{r['period']}" if r["period"] else "")
            lines.append(
                f"| {r['label']} | {r['jaxpend']:.4f} | {r['pybasin']:.4f} | {r['z']:+.2f} | "
                f"{r['bstab']:.4f} | {kind} |"
            )
        lines.append("")
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, "attractors_pybasin.json"), "w") as f:
        json.dump(out, f, indent=2)
    with open(os.path.join(RESULTS, "attractors_pybasin.md"), "w") as f:
        f.write("# jaxpend find_attractors vs pybasin on pybasin's case studies\n\n")
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
