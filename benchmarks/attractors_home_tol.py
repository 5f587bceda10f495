"""Does the early stop change any label? `find_attractors` at several `home_tol` (the
distance to a known cycle that sends a member home) against references that do not
stop early or stop late.

- The paper's pendulum at A = 1.35 over theta0 in [-3.14, 3.14], v0 in [-3, 3]
  (N x N): against `jaxpend basins` (every member 300 + 200 periods).
- x'' + 0.08 x' + x^3 = 0.2 cos t over [-1, 1] x [-0.5, 1] (weakly damped: slow
  convergence, five attractors, intertwined basins): against `find_attractors` with
  home_tol = 1e-4 and 4 consecutive samples.

Printed: the mismatches among the points labelled by both, and the periods a member
ran on average. A correctness check, not a timing.

    python benchmarks/attractors_home_tol.py [--n 128]
"""

import argparse
import json
import os

import numpy as np

import jaxpend

RESULTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")
TOLS = (1e-3, 1e-2, 3e-2)


def _matched(result, reference, same):
    """`result`'s labels as `reference`'s, each attractor matched by `same(a, b)`."""
    out = np.zeros_like(result.labels)
    for a in result.attractors:
        for b in reference:
            if same(a, b):
                out[result.labels == a.id] = b
                break
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=128)
    args = parser.parse_args()
    n = args.n
    rows = []
    grid = {"theta0": np.linspace(-3.14, 3.14, n), "v0": np.linspace(-3, 3, n)}
    fixed = jaxpend.basins(A=1.35, quiet=True, **grid)
    for tol in TOLS:
        r = jaxpend.find_attractors(A=1.35, home_tol=tol, **grid)
        mapped = np.zeros_like(r.labels)
        for a in r.attractors:
            d = np.maximum(
                np.abs(np.mod(fixed.attractor_theta - a.points[0][0] + np.pi, 2 * np.pi) - np.pi),
                np.abs(fixed.attractor_v - a.points[0][1]),
            )
            mapped[r.labels == a.id] = int(np.argmin(d)) + 1
        both = (fixed.labels > 0) & (r.labels > 0)
        rows.append(
            {"case": "pendulum A=1.35 vs basins", "home_tol": tol, "points": int(both.sum()),
             "mismatches": int(np.sum(both & (mapped != fixed.labels))),
             "periods_per_member": float(r.periods.mean())}
        )  # fmt: skip
    duffing = jaxpend.Duffing(delta=0.08, alpha=0.0, beta=1.0, gamma=0.2, omega=1.0)
    box = {"x0": np.linspace(-1, 1, n), "v0": np.linspace(-0.5, 1, (3 * n) // 4)}
    slow = jaxpend.find_attractors(duffing, home_tol=1e-4, consecutive=4, **box)
    for tol in TOLS:
        r = jaxpend.find_attractors(duffing, home_tol=tol, **box)
        mapped = np.zeros_like(r.labels)
        for a in r.attractors:
            best = min(
                slow.attractors,
                key=lambda b: np.abs(b.points[0] - a.points[0]).max() + 10 * (b.period != a.period),
            )
            mapped[r.labels == a.id] = best.id
        both = (slow.labels > 0) & (r.labels > 0)
        rows.append(
            {"case": "Duffing five vs home_tol 1e-4", "home_tol": tol, "points": int(both.sum()),
             "mismatches": int(np.sum(both & (mapped != slow.labels))),
             "periods_per_member": float(r.periods.mean())}
        )  # fmt: skip
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, "attractors_home_tol.json"), "w") as f:
        json.dump(rows, f, indent=2)
    lines = [
        "| case | home_tol | points | mismatches | periods per member |",
        "|---|---|---|---|---|",
    ]
    lines += [
        f"| {r['case']} | {r['home_tol']:g} | {r['points']} | {r['mismatches']} | "
        f"{r['periods_per_member']:.1f} |"
        for r in rows
    ]
    with open(os.path.join(RESULTS, "attractors_home_tol.md"), "w") as f:
        f.write(f"# Early stop and labels ({n} x {n} grids)\n\n" + "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
