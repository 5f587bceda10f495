"""Shared helpers for the benchmark scripts: the reference, timing, machine, tables.

Every benchmark compiles once, waits with `jax.block_until_ready`, takes the median of
repeats, and prints the error against DOP853 (rtol 1e-13) beside every time.
"""

import json
import os
import platform
import statistics
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(HERE, "results")
PAPER = {"g": 10.0, "L": 10.0, "beta": 0.5, "omega": 2.0 / 3.0, "theta0": 0.5, "v0": 0.0}
T1 = 200.0
# The paper's period-1 window, where the error at t = 200 measures the integrator rather
# than chaos (no exponential amplification of the local errors).
WINDOW = (1.30, 1.40)


def rhs(t, y, A):
    g, L, beta, omega = PAPER["g"], PAPER["L"], PAPER["beta"], PAPER["omega"]
    return [y[1], -(g / L) * np.sin(y[0]) - beta * y[1] + A * np.sin(omega * t)]


def rhs_odeint(y, t, A):
    return rhs(t, y, A)


# The brief's rule: a time taken at a 1-minute load average above this, on 2 cores, is
# not a figure. The average also holds the script's own last run (it decays with a time
# constant of a minute), so a script waits for it to fall before each timed run.
QUIET_LOAD = 1.5


def wait_for_quiet(limit: float = QUIET_LOAD, timeout: float = 120.0) -> float:
    """Wait until the 1-minute load average is at most `limit` (what ran before, this
    script's own runs included, has died down), at most `timeout` seconds; returns the
    load average then. Above `limit` after the wait, something else is running: the
    time that follows is provisional."""
    deadline = time.monotonic() + timeout
    load = os.getloadavg()[0]
    while load > limit and time.monotonic() < deadline:
        time.sleep(2.0)
        load = os.getloadavg()[0]
    return load


_REF_CACHE = {}


def reference(A, t1=T1):
    """Final states (len(A), 2) by scipy DOP853 at rtol = atol = 1e-13."""
    from scipy.integrate import solve_ivp

    out = []
    for a in np.asarray(A, dtype=float).reshape(-1):
        key = (float(a), float(t1))
        if key not in _REF_CACHE:
            sol = solve_ivp(
                rhs,
                (0.0, t1),
                [PAPER["theta0"], PAPER["v0"]],
                method="DOP853",
                rtol=1e-13,
                atol=1e-13,
                args=(float(a),),
            )
            _REF_CACHE[key] = sol.y[:, -1]
        out.append(_REF_CACHE[key])
    return np.array(out)


def check_indices(n, k=8):
    """Indices of the (at most k) batch members whose error is measured."""
    return np.unique(np.linspace(0, n - 1, min(k, n)).round().astype(int))


def amplitudes(n):
    """n amplitudes evenly across the period-1 window."""
    return np.linspace(*WINDOW, n) if n > 1 else np.array([sum(WINDOW) / 2])


def max_error(final, A):
    """max |y(200) - reference| over both components and the checked members."""
    final = np.asarray(final).reshape(-1, 2)
    idx = check_indices(len(A))
    return float(np.max(np.abs(final[idx] - reference(np.asarray(A)[idx]))))


def max_error_at(final, A):
    """max |y(200) - reference| for final states (k, 2) of the amplitudes A (k,)."""
    return float(np.max(np.abs(np.asarray(final).reshape(-1, 2) - reference(A))))


def median_time(fn, repeats=3, warmup=1):
    """Median wall time of `fn()` (which must block until its result is ready)."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def machine_info():
    """The machine, the JAX devices and versions, for the header of every table."""
    info = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpu": _cpu_name(),
        "cores": os.cpu_count(),
    }
    try:
        import jax

        import jaxpend  # noqa: F401  (x64 on, as jaxpend's users get it)

        info["jax"] = jax.__version__
        info["jax_devices"] = [str(d) for d in jax.devices()]
        info["jax_backend"] = jax.default_backend()
        info["x64"] = bool(jax.config.jax_enable_x64)
    except Exception as error:  # pragma: no cover - reported, not fatal
        info["jax"] = f"unavailable: {error}"
    for name in ("diffrax", "scipy", "numba", "numpy"):
        try:
            info[name] = __import__(name).__version__
        except Exception:
            pass
    info["gpu"] = _gpu_name()
    try:
        info["load_average"] = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        pass
    return info


def _cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _gpu_name():
    try:
        out = subprocess.run(
            ["nvidia-smi", "--query-gpu=name", "--format=csv,noheader"],
            capture_output=True,
            text=True,
            timeout=10,
        )
        return out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def machine_header(info):
    gpu = info.get("gpu") or "none (no GPU lent to this run; CPU only)"
    return (
        f"Machine: {info['cpu']}, {info['cores']} cores; GPU: {gpu}; "
        f"JAX {info.get('jax')} devices {info.get('jax_devices')}; "
        f"x64={info.get('x64')}; load average at start {info.get('load_average')}"
    )


def markdown_table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        lines.append("| " + " | ".join(_fmt(x) for x in row) + " |")
    return "\n".join(lines)


def _fmt(x):
    if isinstance(x, float):
        if x == 0:
            return "0"
        if abs(x) >= 1e4 or abs(x) < 1e-2:
            return f"{x:.2e}"
        return f"{x:.3g}"
    return str(x)


def write_result(name, text, data=None):
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, f"{name}.md"), "w") as f:
        f.write(text.rstrip() + "\n")
    if data is not None:
        with open(os.path.join(RESULTS, f"{name}.json"), "w") as f:
            json.dump(data, f, indent=1, default=float)
    print(f"wrote {os.path.join(RESULTS, name)}.md")


def run_worker(script, args, env=None, timeout=900):
    """Run `python script --worker ...` as a whole process: (wall seconds, its JSON)."""
    full_env = dict(os.environ)
    full_env.update(env or {})
    start = time.perf_counter()
    out = subprocess.run(
        [sys.executable, script, *args],
        capture_output=True,
        text=True,
        env=full_env,
        timeout=timeout,
    )
    wall = time.perf_counter() - start
    if out.returncode != 0:
        raise RuntimeError(f"worker {args} failed:\n{out.stderr[-3000:]}")
    return wall, json.loads(out.stdout.strip().splitlines()[-1])
