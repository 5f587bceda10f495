"""A GPU run ready to go: scaling to 1e7 trajectories, a 512 x 512 Lyapunov map, and
DiffEqGPU's Lorenz ensemble, in one command and under 8 minutes on one GPU.

Question (issue 12, part 5): what does one named GPU give for jaxpend's workloads, and
how do its figures stand beside the published ensemble-ODE benchmark of DiffEqGPU
(Utkarsh et al., "Automated translation and accelerated solving of differential
equations on multiple GPU platforms", CMAME 2024; scripts and data in
github.com/utkarsh530/GPUODEBenchmarks)?

1. Lorenz ensemble, their workload as their scripts define it (GPU_ODE_Julia/
   bench_lorenz_gpu.jl, GPU_ODE_JAX/bench_diffrax.py): dx = 10 (y - x),
   dy = p x - y - x z, dz = x y - (8/3) z, u0 = (1, 0, 0), t in [0, 1], fixed dt = 0.001
   (1000 steps), float32, p = linspace(0, 21, N), final state only, N = 8, 32, ..., 2^23;
   Tsit5 (order 5, their GPUTsit5 and diffrax.Tsit5), here as jaxpend's unrolled
   explicit step (`jaxpend._numerics.runge_kutta.explicit_rk_step`, 6 stages per step). They report
   the minimum over repeats; we report minimum and median. Their published times
   (fixed dt, GPUTsit5 / JAX diffrax vmap at 2^23: 145 ms / 10038 ms) are in
   `PUBLISHED` below, from their data files; their card is the one their paper names,
   not this run's.
2. Scaling: `jaxpend.period_map` over N = 1e4 .. 1e7 grid points (A in [1.0, 1.5] x 100
   values of omega in [0.6, 0.7]), 12 + 8 drive periods of Dopri8 at 32 steps, float32
   and float64: first call (compile + run) and a second call.
3. Lyapunov map: `jaxpend.lyapunov_map` at 512 x 512 (A in [1.0, 1.6], omega in
   [0.5, 0.9]), transient 200 + 500 periods, float64 (the default) and float32.
4. Attractors (docs/attractors.md): a 512 x 512 basin grid of the paper's pendulum at
   A = 1.35 by `find_attractors` (members stop when home) beside `basins` (300 + 200
   periods for every member), labels compared; basin fractions of 10^4 random states
   at each of 100 values of gamma with matching (`global_continuation`, the
   double-well Duffing of benchmarks/attractors_continuation.py); pybasin's Duffing
   case (x'' + 0.08 x' + x^3 = 0.2 cos t, 10^4 states), for the ratio against
   pybasin's own GPU figure where one is at hand. First and second calls.

`--parts` chooses among lorenz, scaling, lyapunov, attractors (default: all).
`--budget` seconds (default 420) caps the run: scaling sizes that would start after
55% of it, and Lyapunov runs after all of it, are recorded as skipped (each compile
counts: the first call of every new size compiles). Results:
benchmarks/results/gpu_<card>.json (card from the JAX device). `--smoke`: tiny sizes on
any backend, results to a temporary folder, to check that the script runs.

Run: `.venv/bin/python benchmarks/gpu.py` on the GPU machine (jax with CUDA installed);
`.venv/bin/python benchmarks/gpu.py --smoke` anywhere.
"""

import argparse
import json
import os
import re
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _common as C  # noqa: E402

# From github.com/utkarsh530/GPUODEBenchmarks, data/Julia_times_unadaptive.txt and
# data/Jax_times_unadaptive.txt (N, milliseconds; fixed dt, minimum over repeats).
PUBLISHED = {
    "DiffEqGPU GPUTsit5 (EnsembleGPUKernel)": {
        8: 0.231724, 32: 0.208332, 128: 0.232428, 512: 0.209701, 2048: 0.225962,
        8192: 0.238633, 32768: 0.785327, 131072: 3.443626, 524288: 9.74068,
        2097152: 36.68774, 8388608: 145.316839,
    },
    "JAX diffrax Tsit5 vmap": {
        8: 60.93, 32: 61.11, 128: 63.08, 512: 67.59, 2048: 67.75, 8192: 70.77,
        32768: 82.74, 131072: 197.92, 524288: 730.48, 2097152: 2684.09, 8388608: 10038.14,
    },
}  # fmt: skip


def _device():
    import jax

    device = jax.devices()[0]
    kind = getattr(device, "device_kind", None) or device.platform
    return device.platform, kind


def _timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def lorenz(sizes, repeats):
    import diffrax
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    from jaxpend._integration.stepping import tableau_of
    from jaxpend._numerics.runge_kutta import explicit_rk_step

    class Lorenz(eqx.Module):
        p: jax.Array

        def __call__(self, t, y, args):
            x, yy, z = y[0], y[1], y[2]
            return jnp.stack([10.0 * (yy - x), self.p * x - yy - x * z, x * yy - (8 / 3) * z])

    tableau = tableau_of(diffrax.Tsit5())
    dt, steps = 0.001, 1000

    @jax.jit
    def solve(p):
        term = diffrax.ODETerm(Lorenz(p))
        y0 = jnp.stack([jnp.ones_like(p), jnp.zeros_like(p), jnp.zeros_like(p)])

        def step(j, y):
            # t = j dt in float32, as a fixed-step solver computes it; the field is
            # autonomous, so t does not enter the arithmetic.
            return explicit_rk_step(term.vf, tableau, j * jnp.float32(dt), dt, y, None)

        return jax.lax.fori_loop(0, steps, step, y0)

    rows = []
    for n in sizes:
        p = jnp.linspace(0.0, 21.0, n, dtype=jnp.float32)
        _, first = _timed(lambda: jax.block_until_ready(solve(p)))
        times = []
        for _ in range(repeats):
            y, t = _timed(lambda: jax.block_until_ready(solve(p)))
            times.append(t)
        rows.append(
            {
                "n": n,
                "first_call_s": first,
                "min_ms": 1e3 * min(times),
                "median_ms": 1e3 * float(np.median(times)),
            }
        )
        print("lorenz", rows[-1], flush=True)
    # Accuracy of the largest run against DOP853 (rtol 1e-10) on a few members.
    from scipy.integrate import solve_ivp

    y = np.asarray(y, np.float64)
    p = np.asarray(p, np.float64)
    errors = []
    for i in C.check_indices(len(p), 5):

        def rhs(t, u, q=p[i]):
            return [10 * (u[1] - u[0]), q * u[0] - u[1] - u[0] * u[2], u[0] * u[1] - 8 / 3 * u[2]]

        ref = solve_ivp(rhs, (0, 1), [1, 0, 0], method="DOP853", rtol=1e-10, atol=1e-10).y[:, -1]
        errors.append(float(np.max(np.abs(y[:, i] - ref)) / max(1.0, np.max(np.abs(ref)))))
    return {"rows": rows, "max_relative_error_vs_dop853": max(errors), "solver": "Tsit5"}


def scaling(sizes, precisions, transient, samples, deadline):
    import jaxpend

    rows = []
    for precision in precisions:
        for n in sizes:
            if time.perf_counter() > deadline:
                rows.append({"precision": precision, "n": n, "skipped": "over the time budget"})
                continue
            n_omega = 100 if n >= 10**4 else 10
            A = np.linspace(1.0, 1.5, n // n_omega)
            omega = np.linspace(0.6, 0.7, n_omega)

            def call(A=A, omega=omega, precision=precision):
                out = jaxpend.period_map(
                    A=A,
                    omega=omega,
                    transient=transient,
                    samples=samples,
                    precision=precision,
                    quiet=True,
                )
                return np.asarray(out.period)

            _, first = _timed(call)
            period, second = _timed(call)
            rows.append(
                {
                    "precision": precision,
                    "n": int(A.size * omega.size),
                    "first_call_s": first,
                    "second_call_s": second,
                    "period1_fraction": float(np.mean(period == 1)),
                    "steps_per_s": A.size * omega.size * (transient + samples) * 32 / second,
                }
            )
            print("scaling", rows[-1], flush=True)
    return rows


def lyapunov(grid, precisions, periods, transient, deadline):
    import jaxpend

    rows = []
    A, omega = np.linspace(1.0, 1.6, grid), np.linspace(0.5, 0.9, grid)
    for precision in precisions:
        if time.perf_counter() > deadline:
            rows.append({"precision": precision, "skipped": "over the time budget"})
            continue

        def call(precision=precision):
            out = jaxpend.lyapunov_map(
                A=A,
                omega=omega,
                periods=periods,
                transient=transient,
                precision=precision,
                quiet=True,
            )
            return np.asarray(out.lambda_max)

        lam, first = _timed(call)
        row = {
            "precision": precision,
            "grid": grid,
            "periods": periods,
            "transient": transient,
            "first_call_s": first,
            "chaotic_fraction": float(np.mean(lam > 0.01)),
        }
        if time.perf_counter() + first < deadline:
            _, row["second_call_s"] = _timed(call)
        rows.append(row)
        print("lyapunov", row, flush=True)
    return rows


def attractors(side, samples, values, deadline):
    """Part 4 (module docstring): find_attractors beside basins, a continuation, and
    pybasin's Duffing case, each called twice (compile, then warm)."""
    import jaxpend

    rows = {}
    grid = {"theta0": np.linspace(-3.14, 3.14, side), "v0": np.linspace(-3, 3, side)}

    def timed_twice(name, call):
        if time.perf_counter() > deadline:
            rows[name] = {"skipped": "over the time budget"}
            return None
        out, first = _timed(call)
        _, second = _timed(call)
        rows[name] = {"first_call_s": first, "second_call_s": second}
        print("attractors", name, rows[name], flush=True)
        return out

    found = timed_twice(
        "find_attractors_grid", lambda: jaxpend.find_attractors(A=1.35, quiet=True, **grid)
    )
    fixed = timed_twice("basins_grid", lambda: jaxpend.basins(A=1.35, quiet=True, **grid))
    if found is not None and fixed is not None:
        both = (found.labels > 0) & (fixed.labels > 0)
        pairs = {(int(a), int(b)) for a, b in zip(found.labels[both], fixed.labels[both])}
        rows["labels"] = {
            "both_settled": int(both.sum()),
            "label_pairs": sorted(pairs),  # one pair per attractor when they agree
            "mean_periods": float(found.periods.mean()),
        }
        rows["basins_over_attractors"] = (
            rows["basins_grid"]["second_call_s"] / rows["find_attractors_grid"]["second_call_s"]
        )
    well = jaxpend.Duffing(delta=0.15, alpha=-1.0, beta=1.0, gamma=0.2, omega=1.0)
    timed_twice(
        "continuation",
        lambda: jaxpend.global_continuation(
            well, gamma=np.linspace(0.1, 0.4, values), x0=(-2.2, 2.2), v0=(-2.2, 2.2),
            samples=samples, threshold=0.3, quiet=True,
        ),
    )  # fmt: skip
    five = jaxpend.Duffing(delta=0.08, alpha=0.0, beta=1.0, gamma=0.2, omega=1.0)
    result = timed_twice(
        "pybasin_duffing",
        lambda: jaxpend.find_attractors(
            five, x0=(-1, 1), v0=(-0.5, 1), samples=samples, seed=0, quiet=True
        ),
    )
    if result is not None:
        rows["pybasin_duffing"]["fractions"] = sorted(
            (a.period, a.fraction) for a in result.attractors
        )
    return rows


def _schedules(scale_sizes, lyap_grid):
    """The pass's schedule (`jaxpend._integration.blocks`) on this backend for the runs
    below: the flat pass on a GPU, blocks of members on a CPU with a device per core."""
    import jax

    from jaxpend._integration.blocks import AutoSchedule

    cases = {f"period_map N={n}": (n, 2) for n in scale_sizes}
    cases[f"lyapunov_map {lyap_grid}^2"] = (lyap_grid**2, 6)
    out = {"backend": jax.default_backend(), "devices": jax.local_device_count()}
    for name, (members, components) in cases.items():
        schedule = AutoSchedule().resolve(members, components)
        out[name] = {"block": schedule.block, "groups": schedule.groups}
    print("schedules", out, flush=True)
    return out


def main(
    smoke=False, budget=420.0, out_dir=None, parts=("lorenz", "scaling", "lyapunov", "attractors")
):
    start = time.perf_counter()
    deadline = start + budget
    info = C.machine_info()
    platform, kind = _device()
    if smoke:
        lorenz_sizes, repeats = [8, 512], 2
        scale_sizes, transient, samples = [100, 1000], 4, 4
        lyap_grid, lyap_periods, lyap_transient = 8, 20, 10
    else:
        lorenz_sizes, repeats = [2 ** (2 * k + 3) for k in range(11)], 10
        scale_sizes, transient, samples = [10**k for k in range(4, 8)], 12, 8
        lyap_grid, lyap_periods, lyap_transient = 512, 500, 200
    results = {
        "machine": info,
        "platform": platform,
        "device_kind": kind,
        "smoke": smoke,
        "published": PUBLISHED,
        "schedules": _schedules(scale_sizes, lyap_grid),
    }
    if "lorenz" in parts:
        results["lorenz"] = lorenz(lorenz_sizes, repeats)
    # Scaling may use the budget up to 55%, the Lyapunov map and the attractors the rest.
    if "scaling" in parts:
        results["scaling"] = scaling(
            scale_sizes, ("float32", "float64"), transient, samples, start + 0.55 * budget
        )
    if "lyapunov" in parts:
        results["lyapunov_map"] = lyapunov(
            lyap_grid, ("float64", "float32"), lyap_periods, lyap_transient,
            start + (0.8 if "attractors" in parts else 1.0) * budget,
        )  # fmt: skip
    if "attractors" in parts:
        side, states, values = (32, 200, 4) if smoke else (512, 10000, 100)
        results["attractors"] = attractors(side, states, values, deadline)
    results["total_s"] = time.perf_counter() - start
    card = re.sub(r"[^A-Za-z0-9]+", "_", kind).strip("_").lower() or platform
    out_dir = out_dir or (tempfile.mkdtemp() if smoke else C.RESULTS)
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, f"gpu_{card}{'_smoke' if smoke else ''}.json")
    with open(path, "w") as f:
        json.dump(results, f, indent=1, default=float)
    print(f"wrote {path} in {results['total_s']:.0f} s")
    if platform != "gpu" and not smoke:
        print("note: no GPU found; these are CPU figures", file=sys.stderr)
    return results


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true", help="tiny sizes, any backend")
    parser.add_argument("--budget", type=float, default=420.0, help="seconds (default 420)")
    parser.add_argument("--out", default=None, help="folder for the JSON")
    parser.add_argument(
        "--parts",
        nargs="+",
        default=["lorenz", "scaling", "lyapunov", "attractors"],
        choices=["lorenz", "scaling", "lyapunov", "attractors"],
    )
    args = parser.parse_args()
    main(smoke=args.smoke, budget=args.budget, out_dir=args.out, parts=tuple(args.parts))
