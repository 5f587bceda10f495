"""`jaxpend bench`: a quick benchmark of this machine (under a minute), printed as a table.

The paper's problem (t in [0, 200], omega = 2/3) for N amplitudes in the period-1 window
A in [1.30, 1.40]: jaxpend's batched solve against scipy odeint one trajectory at a time
(the paper's call, timed on a few and scaled to N), each with its error at t = 200
against DOP853 at rtol 1e-13; then a stroboscopic sweep's throughput in
trajectory-steps per second. The full benchmarks are in `benchmarks/` (`make bench`).
"""

import time

from ._option_flags import add_option_flags, positive_int
from ._outputs import add_output_flags, print_json

_T1 = 200.0
_WINDOW = (1.30, 1.40)


def add_parser(subparsers, model_name="pendulum"):
    parser = subparsers.add_parser(
        "bench",
        help="quick speed and accuracy check against scipy odeint (< 1 min)",
        description="Time jaxpend against scipy odeint on the paper's problem, with the "
        "error of each at t = 200 against DOP853 (rtol 1e-13), and print a table.",
    )
    parser.add_argument(
        "--n", type=positive_int("--n"), default=2000, help="batch size for jaxpend (default 2000)"
    )
    parser.add_argument(
        "--odeint-subset",
        type=positive_int("--odeint-subset"),
        default=6,
        help="odeint trajectories actually run, then scaled to N (default 6)",
    )
    add_option_flags(parser, ["steps_per_period"])
    parser.add_argument(
        "--repeats",
        type=positive_int("--repeats"),
        default=3,
        help="timed repeats after the first call; the median is shown (default 3)",
    )
    add_output_flags(parser, out=False)
    parser.set_defaults(func=run)


def _median(fn, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return sorted(times)[len(times) // 2]


def run(args) -> int:
    import jax
    import jax.numpy as jnp
    import numpy as np

    from .._analysis.section import stroboscope
    from .._integration.simulate import simulate
    from ..models import DampedDrivenPendulum
    from ._compile_cache import compile_counter

    try:
        from scipy.integrate import odeint, solve_ivp
    except ImportError:  # scipy is in the test and bench extras only
        odeint = solve_ivp = None
    counts = compile_counter()
    n = args.n
    A = np.linspace(*_WINDOW, n) if n > 1 else np.array([sum(_WINDOW) / 2])
    model = DampedDrivenPendulum(A=jnp.asarray(A))
    precision = args.precision

    def solve():
        sol = simulate(model, ts=[_T1], steps_per_period=args.steps_per_period, precision=precision)
        return jax.block_until_ready(sol.ys)

    start = time.perf_counter()
    final = np.asarray(solve())[:, -1, :]
    first = time.perf_counter() - start
    jax_time = _median(solve, args.repeats)
    rows = []
    summary = {
        "n": n,
        "precision": precision,
        "devices": [str(d) for d in jax.devices()],
        "steps_per_period": args.steps_per_period,
    }
    check = np.unique(np.linspace(0, n - 1, min(6, n)).round().astype(int))
    if solve_ivp is not None:

        def rhs(t, y, a):
            return [y[1], -np.sin(y[0]) - 0.5 * y[1] + a * np.sin(2.0 / 3.0 * t)]

        def reference(amplitudes):
            """The states at _T1 by DOP853 at rtol = atol = 1e-13, one per amplitude."""
            return np.array(
                [
                    solve_ivp(
                        rhs,
                        (0.0, _T1),
                        [0.5, 0.0],
                        method="DOP853",
                        rtol=1e-13,
                        atol=1e-13,
                        args=(float(a),),
                    ).y[:, -1]
                    for a in amplitudes
                ]
            )

        ref = reference(A[check])
        jax_error = float(np.max(np.abs(final[check] - ref)))
        subset = A[np.linspace(0, n - 1, min(args.odeint_subset, n)).round().astype(int)]
        t_grid = np.linspace(0.0, _T1, 20000)
        start = time.perf_counter()
        od = [
            odeint(lambda y, t, a: rhs(t, y, a), [0.5, 0.0], t_grid, args=(float(a),))[-1]
            for a in subset
        ]
        per = (time.perf_counter() - start) / len(subset)
        od_ref = reference(subset)
        od_error = float(np.max(np.abs(np.array(od) - od_ref)))
    else:
        jax_error = od_error = per = float("nan")
    rows.append(
        (f"jaxpend simulate, Dopri8/{args.steps_per_period}, batch", jax_time, jax_error, 1.0)
    )
    rows.append(("scipy odeint (paper's call) x N", per * n, od_error, per * n / jax_time))
    summary.update(
        jaxpend_s=jax_time,
        jaxpend_first_call_s=first,
        jaxpend_error=jax_error,
        odeint_s=per * n,
        odeint_error=od_error,
        speedup_vs_odeint=per * n / jax_time,
    )

    # Stroboscopic sweep throughput: trajectory-steps per second.
    n_strobo, periods = 4 * n, 20

    def sweep():
        return jax.block_until_ready(
            stroboscope(model_s, transient=periods - 1, samples=1, precision=precision).theta
        )

    model_s = DampedDrivenPendulum(A=jnp.linspace(1.0, 1.5, n_strobo))
    sweep()
    sweep_time = _median(sweep, args.repeats)
    steps = n_strobo * periods * 32
    summary.update(
        sweep_n=n_strobo,
        sweep_periods=periods,
        sweep_s=sweep_time,
        sweep_trajectory_steps_per_s=steps / sweep_time,
        compile_counts=counts,
    )

    if args.json:
        print_json(summary)
        return 0
    print(
        f"jaxpend bench: paper problem to t = {_T1:g} s, N = {n}, {precision}, "
        f"devices {summary['devices']}"
    )
    print(f"{'method':44s} {'time, s':>10s} {'error t=200':>12s} {'x faster':>9s}")
    for name, t, err, ratio in rows:
        print(f"{name:44s} {t:10.4g} {err:12.2e} {ratio:9.3g}")
    print(
        f"jaxpend first call (trace + compile + run): {first:.2f} s; XLA compiles "
        f"{counts['compiles']}, persistent-cache hits {counts['cache_hits']}"
    )
    print(
        f"stroboscopic sweep: {n_strobo} x {periods} periods x 32 steps in "
        f"{sweep_time:.3f} s = {steps / sweep_time:.3g} trajectory-steps/s"
    )
    print(
        f"(odeint timed on {min(args.odeint_subset, n)} trajectories and scaled to N; "
        "full benchmarks: make bench)"
    )
    return 0
