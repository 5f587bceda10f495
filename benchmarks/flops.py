"""Where the time goes: flops per Dopri8 step, the rate achieved, and what limits it.

Question (issue 12, part 4; Speed III, item 4): how close does the stroboscopic sweep
come to this CPU's peak, on one and on two host devices, beside the same method as a
hand-written parallel numba loop, and what limits each configuration: compute, memory
or overhead?

1. Count the operations of one step per trajectory from the Dopri8 tableau and the
   pendulum's field: stages evaluated (those whose weights in the solution are not all
   zero), times the field's cost, plus the combinations y + sum a_ij k_j (one multiply
   and one add per non-zero a_ij and b_j, per component) and k = h f. The field's cost
   (and `fast_sin`'s) is counted from its jaxpr: every elementwise primitive whose
   result has the batch's size. The whole step's jaxpr is counted the same way, as a
   check; and the bytes a step moves through the stage arrays, from the tableau.
2. Measure, side by side in one run, N amplitudes from 10^3 to 10^6: `jaxpend.bifurcation`
   (the sweep engine, default chunks) with 1 and 2 host devices, with XLA's loops
   dispatched stage by stage (its default, what a Python user gets) and compiled as
   single kernels (`HOISTED_LOOPS_FLAG`, what the CLI sets with JAXPEND_HOISTED_LOOPS=1), in
   float64 and float32; and the same method as a parallel numba loop
   (`_numba_dopri8.py`, both cores) with jaxpend's fast sine and with libm's. Every
   configuration is a process of its own that stays up (compiled once) and the runs
   take turns (A, B, C, ..., A, B, C, ...), so that the machine's load falls on all of
   them alike; each row is the median of `--repeats`, with the load average beside it.
3. The evidence for what limits each row: the pass alone on 2 devices against its
   block size (flat, 32 .. 4096 members), with and without hoisted loops; the compiled
   chunk program's structure (stage kernels per step, kernels XLA splits over threads,
   hoisted loops); and the time per CPU-second next to the wall time.
4. The peak: cores x vector lanes (from the avx512f / avx2 flags) x FMA units x 2 flops
   x clock, read from /proc/cpuinfo; FMA units per core are an assumption
   (`--fma-units`, default 2), stated in the table.

Run: `.venv/bin/python benchmarks/flops.py` (about 10 min on 2 cores; `--quick` for a
smoke test; `--recount` rebuilds the tables from results/flops.json).
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import _common as C  # noqa: E402

# Primitives that are one floating-point operation per element.
FLOP_PRIMITIVES = {"add", "sub", "mul", "div", "neg", "max", "min"}
# Elementwise primitives that are not flops but still cost an instruction per element.
OTHER_PRIMITIVES = {
    "round", "select_n", "convert_element_type", "and", "eq", "ne", "ge", "gt", "le",
    "lt", "abs", "rem", "floor", "sign", "not", "or", "sin", "cos", "integer_pow",
}  # fmt: skip
DEVICES_FLAG = "--xla_force_host_platform_device_count=2"
STEPS = 32
# Work per timed run: at least `MIN_PERIODS` periods and about `STEPS_PER_RUN` member
# steps (so that small batches are timed over long enough), at most `MAX_PERIODS`.
MIN_PERIODS, MAX_PERIODS, STEPS_PER_RUN = 5, 2000, 4e7
SIZES = (1000, 10_000, 20_000, 100_000, 1_000_000)
QUICK_SIZES = (4000,)
SCAN_BLOCKS = ("flat", 32, 64, 128, 256, 512, 1024, 4096)


def _hoisted_flag():
    from jaxpend._integration.blocks import HOISTED_LOOPS_FLAG

    return HOISTED_LOOPS_FLAG


def configurations(quick=False):
    """(name, worker kind, XLA_FLAGS, precisions) of every configuration measured."""
    hoisted = _hoisted_flag()
    rows = [
        ("jaxpend, 2 devices, hoisted loops (JAXPEND_HOISTED_LOOPS=1)", "jaxpend",
         f"{DEVICES_FLAG} {hoisted}", ("float64", "float32")),
        ("jaxpend, 1 device, hoisted loops", "jaxpend", hoisted, ("float64", "float32")),
        ("jaxpend, 2 devices, XLA default (the CLI)", "jaxpend", DEVICES_FLAG, ("float64",)),
        ("jaxpend, 1 device, XLA default (a script)", "jaxpend", "", ("float64",)),
        ("numba Dopri8, fast sine, 2 threads", "numba-fast", "", ("float64",)),
        ("numba Dopri8, libm sine, 2 threads", "numba-libm", "", ("float64",)),
    ]  # fmt: skip
    return rows[:1] + rows[4:5] if quick else rows


def periods_for(n):
    return int(min(MAX_PERIODS, max(MIN_PERIODS, round(STEPS_PER_RUN / (n * STEPS)))))


# ---------------------------------------------------------------------------------------
# 1. Counts.


def _count(jaxpr, size, counts):
    """Per-element counts of the elementwise primitives of `jaxpr` (recursing into calls)."""
    for eqn in jaxpr.eqns:
        for sub in _subjaxprs(eqn):
            _count(sub, size, counts)
        name = eqn.primitive.name
        if name in FLOP_PRIMITIVES or name in OTHER_PRIMITIVES:
            elements = int(np.prod(eqn.outvars[0].aval.shape))
            if elements >= size:  # per-member work (scalars, e.g. t + c h, are free)
                counts[name] = counts.get(name, 0) + elements / size
    return counts


def _subjaxprs(eqn):
    import jax

    for value in eqn.params.values():
        for v in value if isinstance(value, (tuple, list)) else (value,):
            if isinstance(v, jax.extend.core.ClosedJaxpr):
                yield v.jaxpr
            elif isinstance(v, jax.extend.core.Jaxpr):
                yield v


def _flops(counts):
    return sum(v for k, v in counts.items() if k in FLOP_PRIMITIVES)


def _others(counts):
    return sum(v for k, v in counts.items() if k in OTHER_PRIMITIVES)


def count_step(dtype, every_parameter=False):
    """Counts per trajectory: the tableau's arithmetic, the field's, fast_sin's, the step's.

    The measured sweep varies A only, so g / L, omega and the drive period are scalars
    and the drive term sin(omega t) is one scalar per stage (not counted).
    `every_parameter=True` counts a batch in which every parameter differs per member
    (an (A, omega) map: the drive sine is then per member too).
    """
    import jax
    import jax.numpy as jnp

    import jaxpend
    from jaxpend._integration.stepping import DEFAULT_SOLVER, PhaseTime, tableau_of
    from jaxpend._numerics.runge_kutta import VectorFieldTerm, explicit_rk_step
    from jaxpend._numerics.sin import sin

    n = 4096
    model = jaxpend.DampedDrivenPendulum(A=jnp.linspace(1.0, 1.5, n, dtype=dtype))
    model = jax.tree_util.tree_map(
        lambda p: jnp.broadcast_to(jnp.asarray(p, dtype), (n,) if every_parameter else p.shape),
        model,
    )
    term = VectorFieldTerm(PhaseTime(model, model.drive_period))
    y = jnp.zeros((2, n), dtype)
    tableau = tableau_of(DEFAULT_SOLVER)
    a_lower, b_sol, _ = tableau
    last = max(i for i, b in enumerate(b_sol) if b != 0.0)
    stages = last + 1
    nonzero_a = sum(sum(1 for w in row if w != 0.0) for row in a_lower[:last])
    nonzero_b = sum(1 for w in b_sol if w != 0.0)
    components = 2
    combination = 2 * (nonzero_a + nonzero_b) * components  # a multiply and an add each
    scale = stages * components  # k = h f
    zero = jnp.zeros((), dtype)
    sin_counts = _count(jax.make_jaxpr(sin)(y[0]).jaxpr, n, {})
    field_counts = _count(jax.make_jaxpr(lambda y: term.vf(zero, y, None))(y).jaxpr, n, {})
    h = 1.0 / STEPS
    step_counts = _count(
        jax.make_jaxpr(lambda y: explicit_rk_step(term.vf, tableau, zero, h, y, None))(y).jaxpr,
        n,
        {},
    )
    per_step = stages * _flops(field_counts) + combination + scale
    # Bytes through the stage arrays per member and step: stage i reads y and the
    # stages its row uses and writes its own; the solution reads y and the b-weighted
    # stages and writes y (2 components each).
    itemsize = jnp.dtype(dtype).itemsize
    stage_reads = 1 + sum(1 + sum(1 for w in row if w != 0.0) for row in a_lower[:last])
    arrays = stage_reads + stages + (1 + nonzero_b) + 1
    stage_bytes = arrays * components * itemsize
    return {
        "dtype": str(jnp.dtype(dtype)),
        "stages": stages,
        "nonzero_a": nonzero_a,
        "nonzero_b": nonzero_b,
        "combination_flops": combination,
        "scale_flops": scale,
        "sin_flops": _flops(sin_counts),
        "sin_other_ops": _others(sin_counts),
        "field_flops": _flops(field_counts),
        "field_other_ops": _others(field_counts),
        "per_step_from_tableau": per_step,
        "per_step_other_ops_from_tableau": stages * _others(field_counts),
        "per_step_from_jaxpr": _flops(step_counts),
        "per_step_other_ops_from_jaxpr": _others(step_counts),
        "stage_bytes_per_step": stage_bytes,
        "step_counts": step_counts,
    }


def cpu_peak(fma_units):
    flags, model, mhz = set(), "unknown", None
    with open("/proc/cpuinfo") as f:
        for line in f:
            key, _, value = line.partition(":")
            key = key.strip()
            if key == "flags" and not flags:
                flags = set(value.split())
            elif key == "model name" and model == "unknown":
                model = value.strip()
            elif key == "cpu MHz" and mhz is None:
                mhz = float(value)
    bits = 512 if "avx512f" in flags else 256 if "avx2" in flags else 128
    cores = os.cpu_count()
    out = {"model": model, "mhz": mhz, "cores": cores, "vector_bits": bits}
    out["fma"] = "fma" in flags
    out["fma_units"] = fma_units
    for name, width in (("float64", 64), ("float32", 32)):
        lanes = bits // width
        out[f"lanes_{name}"] = lanes
        out[f"peak_{name}_gflops"] = cores * lanes * fma_units * 2 * mhz / 1e3
    return out


# ---------------------------------------------------------------------------------------
# 2. Workers: one process per configuration, answering timing requests on stdin.


def _cpu_seconds():
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def equal_chunk(n, devices, per_device=16384):
    """The chunk size that splits n members into equal chunks of at most the engine's
    default per device (a multiple of 8 x devices): no chunk is mostly padding."""
    quantum = 8 * devices
    chunks = -(-n // (per_device * devices))
    return -(-(-(-n // chunks)) // quantum) * quantum


def default_chunk_work(n, devices, per_device=16384):
    """Members the engine computes for n with its default chunk (padding included) / n."""
    quantum = 8 * devices
    chunk = -(-min(n, per_device * devices) // quantum) * quantum
    return -(-n // chunk) * chunk / n


def _jaxpend_runner(request):
    import jax

    import jaxpend

    n, periods, precision = request["n"], request["periods"], request["precision"]
    A = np.linspace(1.0, 1.5, n)
    if request.get("what") == "pass":
        return _pass_runner(A, periods, precision, request.get("block"))

    chunk = equal_chunk(n, jax.local_device_count())

    def run():
        # samples = 2 is the engine's minimum; the period detection on 2 samples is
        # negligible next to the integration.
        return jaxpend.bifurcation(
            A=A, transient=periods - 2, samples=2, precision=precision, chunk_size=chunk,
            quiet=True,
        ).period  # fmt: skip

    return run


def _pass_runner(A, periods, precision, block):
    """The pass alone (the engine's chunk program without its outputs), sharded over the
    devices as the engine shards a chunk, with the schedule forced."""
    import jax
    import jax.numpy as jnp

    import jaxpend
    from jaxpend._integration.blocks import FLAT, BlockSchedule
    from jaxpend._integration.one_pass import integrate_pass
    from jaxpend._integration.stepping import DEFAULT_SOLVER

    devices = jax.devices()
    mesh = jax.sharding.Mesh(np.asarray(devices), ("batch",))
    shard = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec(None, "batch"))
    n = len(A)
    schedule = FLAT if block == "flat" else BlockSchedule(int(block), groups=len(devices))
    dtype = jnp.dtype(precision)
    a = jax.device_put(
        A.astype(dtype), jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("batch"))
    )
    y0 = jax.device_put(np.stack([np.full(n, 0.5), np.zeros(n)]).astype(dtype), shard)
    fixed = {
        k: np.asarray(v, dtype) for k, v in dict(g=10.0, L=10.0, beta=0.5, omega=2 / 3).items()
    }

    @jax.jit
    def program(a, y0):
        model = jaxpend.DampedDrivenPendulum(
            A=a, **{k: np.asarray(v, dtype) for k, v in fixed.items()}
        )
        record = integrate_pass(
            model, y0, angles=(0,), transient=periods - 1, periods=1, samples=1,
            solver=DEFAULT_SOLVER, steps_per_period=STEPS, schedule=schedule,
        )  # fmt: skip
        return record.samples

    return lambda: jax.block_until_ready(program(a, y0))


def _numba_runner(request, sine):
    import _numba_dopri8

    A = np.linspace(1.0, 1.5, request["n"])
    return lambda: _numba_dopri8.periods_final_state(A, periods=request["periods"], sine=sine)


def worker(kind):
    """Answer one JSON request per stdin line with one JSON line: the first request of a
    kind compiles (and runs once); every request then times one run."""
    if kind == "jaxpend":
        import jax

        import jaxpend  # noqa: F401  (x64 on)

        print(json.dumps({"devices": len(jax.devices())}), flush=True)
    else:
        print(json.dumps({"devices": 0}), flush=True)
    runners = {}
    for line in sys.stdin:
        request = json.loads(line)
        key = json.dumps(request, sort_keys=True)
        if key not in runners:
            if kind == "jaxpend":
                runners[key] = _jaxpend_runner(request)
            else:
                runners[key] = _numba_runner(request, kind.split("-")[1])
            runners[key]()  # compile and warm up
        load = os.getloadavg()[0]
        cpu, start = _cpu_seconds(), time.perf_counter()
        runners[key]()
        wall = time.perf_counter() - start
        print(json.dumps({"s": wall, "cpu_s": _cpu_seconds() - cpu, "load": load}), flush=True)


class Worker:
    def __init__(self, kind, xla_flags):
        env = dict(os.environ, JAX_PLATFORMS="cpu", XLA_FLAGS=xla_flags)
        # The same jaxpend as this process (an installed checkout, or PYTHONPATH).
        env["PYTHONPATH"] = os.pathsep.join([HERE, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
        self.process = subprocess.Popen(
            [sys.executable, os.path.abspath(__file__), "--worker", kind],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        )
        self.devices = self._read()["devices"]

    def _read(self):
        line = self.process.stdout.readline()
        if not line:
            raise RuntimeError("a benchmark worker died (its stderr is above)")
        return json.loads(line)

    def time(self, **request):
        self.process.stdin.write(json.dumps(request) + "\n")
        self.process.stdin.flush()
        return self._read()

    def close(self):
        self.process.stdin.close()
        self.process.wait(timeout=60)


def measure(configs, sizes, repeats, scan_n, scan_repeats, scan_blocks=SCAN_BLOCKS, save=None):
    """Timings of every (configuration, precision, N), taken in turns, and the scan;
    `save(timings, scan)` after each size (a crash keeps what was measured)."""
    workers = {name: Worker(kind, flags) for name, kind, flags, _ in configs}
    timings, scan = [], []
    save = save or (lambda timings, scan: None)
    try:
        for n in sizes:
            periods = periods_for(n)
            jobs = [
                (name, precision)
                for name, kind, _, precisions in configs
                for precision in precisions
            ]
            for job in jobs:  # the first request compiles, outside the turns
                workers[job[0]].time(n=n, periods=periods, precision=job[1])
            samples = {job: [] for job in jobs}
            for _ in range(repeats):
                for name, precision in jobs:
                    samples[(name, precision)].append(
                        workers[name].time(n=n, periods=periods, precision=precision)
                    )
            for (name, precision), runs in samples.items():
                timings.append(_summary(name, precision, n, periods, runs))
                print(json.dumps(timings[-1]), flush=True)
            save(timings, scan)
        if scan_n:
            periods = periods_for(scan_n)
            for name in (configs[0][0], "jaxpend, 2 devices, XLA default (the CLI)"):
                if name not in workers:
                    continue
                jobs = [dict(what="pass", n=scan_n, periods=periods, precision="float64", block=b)
                        for b in scan_blocks]  # fmt: skip
                for job in jobs:
                    workers[name].time(**job)
                runs = {str(job["block"]): [] for job in jobs}
                for _ in range(scan_repeats):
                    for job in jobs:
                        runs[str(job["block"])].append(workers[name].time(**job))
                for block, rs in runs.items():
                    scan.append(_summary(name, "float64", scan_n, periods, rs) | {"block": block})
                    print(json.dumps(scan[-1]), flush=True)
                save(timings, scan)
    finally:
        for w in workers.values():
            w.close()
    return timings, scan


def _summary(name, precision, n, periods, runs):
    return {
        "what": name,
        "precision": precision,
        "n": n,
        "periods": periods,
        "s": float(np.median([r["s"] for r in runs])),
        "cpu_s": float(np.median([r["cpu_s"] for r in runs])),
        "load": float(np.median([r["load"] for r in runs])),
        "load_max": float(np.max([r["load"] for r in runs])),
        "runs": len(runs),
    }


# ---------------------------------------------------------------------------------------
# 3. The compiled chunk program's structure.


def structure(xla_flags, n=20_000):
    """Run in a subprocess under `xla_flags`: the chunk program's kernels, from XLA's
    optimised HLO text."""
    code = f"""
import json, numpy as np, jax, jaxpend
import jaxpend._engine.executor as engine
from jaxpend._integration.blocks import AutoSchedule
texts = []
apply = engine._apply_jit
def spy(kernel, model, y0):
    texts.append(apply.lower(kernel, model, y0).compile().as_text())
    return apply(kernel, model, y0)
engine._apply_jit = spy
jaxpend.bifurcation(A=np.linspace(1, 1.5, {n}), transient=3, samples=2, quiet=True)
text = texts[0]
# The innermost while body: the computation with the most stage fusions.
bodies = {{}}
name = None
for line in text.splitlines():
    if line and not line.startswith(" ") and "{{" in line:
        name = line.split(" ")[0]
        bodies[name] = []
    elif name is not None:
        bodies[name].append(line)
stage = max(bodies.values(), key=lambda lines: sum(" fusion(" in l for l in lines))
schedule = AutoSchedule().resolve({n}, 2)
print(json.dumps({{
    "devices": len(jax.devices()),
    "schedule": [schedule.block, schedule.groups],
    "kernels_in_step_loop": sum(" fusion(" in l for l in stage),
    "split_over_threads_in_step_loop": sum("outer_dimension_partitions" in l for l in stage),
    "split_over_threads_in_program": text.count("outer_dimension_partitions"),
    "hoisted_loops": text.count("xla_cpu_small_call"),
}}))
"""
    env = dict(os.environ, JAX_PLATFORMS="cpu", XLA_FLAGS=xla_flags)
    env["PYTHONPATH"] = os.pathsep.join([HERE, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    if done.returncode:
        return {"error": done.stderr[-500:]}
    return json.loads(done.stdout.splitlines()[-1])


# ---------------------------------------------------------------------------------------
# 4. Tables.


def _rate_rows(timings, counts, peak):
    rows = []
    for t in timings:
        steps = t["n"] * t["periods"] * STEPS
        per_step = counts[t["precision"]]["per_step_from_tableau"]
        gflops = steps * per_step / t["s"] / 1e9
        devices = 2 if "2 devices" in t["what"] else 1
        rows.append(
            t
            | {
                "default_chunk_work": default_chunk_work(t["n"], devices)
                if t["what"].startswith("jaxpend")
                else 1.0,
                "Msteps_s": steps / t["s"] / 1e6,
                "Msteps_cpu_s": steps / t["cpu_s"] / 1e6 if t["cpu_s"] > 0 else float("nan"),
                "gflops": gflops,
                "pct_peak": 100 * gflops / peak[f"peak_{t['precision']}_gflops"],
            }
        )
    return rows


def _find(rows, what, precision, n):
    for r in rows:
        if r["what"] == what and r["precision"] == precision and r["n"] == n:
            return r
    return None


def _limits(rows, configs):
    """A one-line reading per configuration, from the measured rates (see the page)."""
    notes = {}
    by = {name: [r for r in rows if r["what"] == name and r["precision"] == "float64"]
          for name, *_ in configs}  # fmt: skip
    for name, rs in by.items():
        if not rs:
            continue
        rs = sorted(rs, key=lambda r: r["n"])
        best = max(r["Msteps_cpu_s"] for r in rs)
        small = rs[0]
        parts = []
        if small["Msteps_cpu_s"] < 0.8 * best:
            parts.append(f"overhead at N = {small['n']} ({small['Msteps_cpu_s']:.3g} of "
                         f"{best:.3g} M steps per CPU-second)")  # fmt: skip
        large = rs[-1]
        if large["Msteps_cpu_s"] < 0.85 * best:
            parts.append(f"memory or chunking at N = {large['n']} "
                         f"({large['Msteps_cpu_s']:.3g} per CPU-second)")  # fmt: skip
        parts.append(f"compute elsewhere ({best:.3g} M steps per CPU-second at best)")
        notes[name] = "; ".join(parts)
    return notes


def report(meta, timings, scan, structures, counts, peak, configs):
    c64, c32 = counts["float64"], counts["float32"]
    rows = _rate_rows(timings, counts, peak)
    scan_rows = _rate_rows(scan, counts, peak)
    loads = [r["load_max"] for r in rows + scan_rows]
    provisional = max(loads, default=0) > 1.5
    md = [
        "# Where the time goes: flops per Dopri8 step, the rate achieved, what limits it\n",
        C.machine_header(meta["machine"]) + "\n",
        f"Command: `.venv/bin/python benchmarks/flops.py{' --quick' if meta['quick'] else ''}`; "
        f"N amplitudes in [1.0, 1.5], 32 Dopri8 steps per period, "
        f"{meta['repeats']} timed runs per row taken in turns (medians), each configuration "
        "a process of its own compiled once; periods per run in the tables.\n",
    ]
    if provisional:
        md.append(
            f"**Provisional figures: the load average reached {max(loads):.1f} during the "
            "runs (above 1.5 on these cores); the rates per CPU-second are less affected "
            "than the wall-clock ones, and ratios of rows taken in turns more than either.**\n"
        )
    md += [
        "## Count per trajectory and step\n",
        C.markdown_table(
            ["item", "count"],
            [
                ["stages evaluated (b_j or a later stage uses them)", c64["stages"]],
                ["non-zero a_ij in those stages", c64["nonzero_a"]],
                ["non-zero b_j", c64["nonzero_b"]],
                ["combination flops, 2 x (a + b) x 2 components", c64["combination_flops"]],
                ["k = h f, stages x 2", c64["scale_flops"]],
                [
                    "fast_sin float64: flops + other elementwise ops",
                    f"{c64['sin_flops']:.0f} + {c64['sin_other_ops']:.0f}",
                ],
                [
                    "fast_sin32 float32: flops + other ops",
                    f"{c32['sin_flops']:.0f} + {c32['sin_other_ops']:.0f}",
                ],
                [
                    "field, A per member (the sweep measured): flops + other ops",
                    f"{c64['field_flops']:.0f} + {c64['field_other_ops']:.0f}",
                ],
                [
                    "**flops per step** = stages x field + combination + k",
                    f"**{c64['per_step_from_tableau']:.0f}** (float32: "
                    f"{c32['per_step_from_tableau']:.0f})",
                ],
                [
                    "same with every parameter per member (drive sine per member too)",
                    f"field {counts['float64_every_parameter']['field_flops']:.0f}, step "
                    f"{counts['float64_every_parameter']['per_step_from_tableau']:.0f}",
                ],
                [
                    "check: flops in the step's jaxpr (+ other ops)",
                    f"{c64['per_step_from_jaxpr']:.0f} + "
                    f"{c64['per_step_other_ops_from_jaxpr']:.0f}",
                ],
                [
                    "bytes through the stage arrays per step, float64 (reads + writes)",
                    f"{c64['stage_bytes_per_step']:.0f}",
                ],
            ],
        ),  # fmt: skip
        "\n## Peak of this CPU\n",
        f"{peak['model']}, {peak['cores']} cores at {peak['mhz']:.0f} MHz (cpu MHz in "
        f"/proc/cpuinfo; turbo unknown under a hypervisor), {peak['vector_bits']}-bit "
        f"vectors ({peak['lanes_float64']} float64 / {peak['lanes_float32']} float32 "
        f"lanes), FMA {peak['fma']}, {peak['fma_units']} FMA units per core (assumed): "
        f"peak {peak['peak_float64_gflops']:.0f} GFLOP/s float64, "
        f"{peak['peak_float32_gflops']:.0f} GFLOP/s float32 "
        f"({peak['peak_float64_gflops'] * 1e3 / c64['per_step_from_tableau']:.0f} M steps/s "
        "float64).\n",
        "## Achieved, side by side\n",
        C.markdown_table(
            [
                "implementation",
                "precision",
                "N",
                "periods",
                "M steps/s",
                "per CPU-s",
                "GFLOP/s",
                "% of peak",
                "load",
                "default chunks: work / N",
            ],
            [
                [
                    r["what"],
                    r["precision"],
                    r["n"],
                    r["periods"],
                    r["Msteps_s"],
                    r["Msteps_cpu_s"],
                    r["gflops"],
                    r["pct_peak"],
                    r["load"],
                    r["default_chunk_work"],
                ]
                for r in rows
            ],
        ),  # fmt: skip
        "\n`M steps/s`: member steps per wall-clock second; `per CPU-s`: per second of CPU "
        "time of the whole process (all its threads, spinning included), which the other "
        "jobs on the machine disturb less; `load`: the load average before the runs "
        "(median); the engine's chunks here split N evenly (`chunk_size`), and the last "
        "column is the work its default chunks (16384 members per device, the last one "
        "padded) would add. Rates use "
        f"{c64['per_step_from_tableau']:.0f} flops per step in float64 and "
        f"{c32['per_step_from_tableau']:.0f} in float32 (the method's count; libm's sine "
        "executes other instructions).\n",
    ]
    md += _ratios(rows, configs)
    if scan_rows:
        md += [
            f"\n## The pass against its block size (N = {scan_rows[0]['n']}, 2 devices)\n",
            "The pass alone (transient only, sharded over the 2 devices as the engine shards "
            "a chunk), its schedule forced: `flat` is the whole share of a device at once.\n",
            C.markdown_table(
                ["configuration", "block (members)", "M steps/s", "per CPU-s", "load"],
                [
                    [r["what"], r["block"], r["Msteps_s"], r["Msteps_cpu_s"], r["load"]]
                    for r in scan_rows
                ],
            ),  # fmt: skip
        ]
    if structures:
        md += [
            "\n## The compiled chunk program (N = 20000)\n",
            C.markdown_table(
                [
                    "XLA_FLAGS",
                    "devices",
                    "schedule (block, groups)",
                    "stage kernels per step loop",
                    "of them split over threads",
                    "split kernels in the program",
                    "hoisted loops",
                ],
                [
                    # A failed probe says so (its error's last line), not a row of None.
                    [flags or "(none)", "failed: " + s["error"].strip().splitlines()[-1]] + [""] * 5
                    if "error" in s
                    else [
                        flags or "(none)",
                        s.get("devices"),
                        s.get("schedule"),
                        s.get("kernels_in_step_loop"),
                        s.get("split_over_threads_in_step_loop"),
                        s.get("split_over_threads_in_program"),
                        s.get("hoisted_loops"),
                    ]
                    for flags, s in structures.items()
                ],
            ),  # fmt: skip
        ]
    notes = _limits(rows, configs)
    if notes:
        md += ["\n## What limits each row (automatic reading; the discussion is in "
               "benchmarks/README.md)\n"]  # fmt: skip
        md += [f"- {name}: {note}" for name, note in notes.items()]
    return "\n".join(md), rows, scan_rows


def _ratios(rows, configs):
    hoisted = "jaxpend, 2 devices, hoisted loops (JAXPEND_HOISTED_LOOPS=1)"
    one = "jaxpend, 1 device, hoisted loops"
    default2, default1 = (
        "jaxpend, 2 devices, XLA default (the CLI)",
        "jaxpend, 1 device, XLA default (a script)",
    )
    pairs = [
        ("2 devices / 1 device, hoisted loops", hoisted, one),
        ("2 devices / 1 device, XLA default", default2, default1),
        ("jaxpend (CLI) / numba fast sine", default2, "numba Dopri8, fast sine, 2 threads"),
        ("jaxpend hoisted / numba fast sine", hoisted, "numba Dopri8, fast sine, 2 threads"),
        ("jaxpend hoisted / jaxpend 2 devices, XLA default", hoisted, default2),
        ("jaxpend hoisted / jaxpend 1 device, XLA default", hoisted, default1),
    ]
    sizes = sorted({r["n"] for r in rows})
    table = []
    for label, a, b in pairs:
        line = [label]
        for n in sizes:
            ra, rb = _find(rows, a, "float64", n), _find(rows, b, "float64", n)
            line.append(ra["Msteps_s"] / rb["Msteps_s"] if ra and rb else "-")
        table.append(line)
    for name in (hoisted, one):
        line = [f"float32 / float64, {name}"]
        for n in sizes:
            r32, r64 = _find(rows, name, "float32", n), _find(rows, name, "float64", n)
            line.append(r32["Msteps_s"] / r64["Msteps_s"] if r32 and r64 else "-")
        table.append(line)
    return [
        "\n## Ratios (wall-clock rates, same run)\n",
        C.markdown_table(["ratio"] + [f"N = {n}" for n in sizes], table),
    ]


def main(quick=False, fma_units=2, write=True, recount=False, repeats=None):
    import jax

    f64, f32 = jax.numpy.float64, jax.numpy.float32
    counts = {"float64": count_step(f64), "float32": count_step(f32)}
    counts["float64_every_parameter"] = count_step(f64, every_parameter=True)
    peak = cpu_peak(fma_units)
    configs = configurations(quick)
    if recount:
        with open(os.path.join(C.RESULTS, "flops.json")) as f:
            old = json.load(f)
        meta, structures = old["meta"], old["structures"]
        timings, scan = old["timings"], old["scan"]
        configs = [tuple(c) for c in old["configs"]]
    else:
        repeats = repeats or (1 if quick else 3)
        meta = {"machine": C.machine_info(), "quick": quick, "repeats": repeats}
        hoisted = _hoisted_flag()
        structures = {}
        if not quick:
            for flags in (f"{DEVICES_FLAG} {hoisted}", DEVICES_FLAG):
                structures[flags] = structure(flags)

        def save(timings, scan):
            if write:
                C.write_result(
                    "flops" + ("_quick" if quick else ""),
                    "(partial: the run is still going or failed)",
                    {"meta": meta | {"partial": True}, "configs": configs_json,
                     "timings": timings, "scan": scan, "structures": structures},
                )  # fmt: skip

        configs_json = [list(c[:3]) + [list(c[3])] for c in configs]
        timings, scan = measure(
            configs,
            QUICK_SIZES if quick else SIZES,
            repeats,
            scan_n=4096 if quick else 20_000,
            scan_repeats=repeats,
            scan_blocks=("flat", 64, 256) if quick else SCAN_BLOCKS,
            save=save,
        )
        meta["load_end"] = os.getloadavg()[0]
    markdown, rows, scan_rows = report(meta, timings, scan, structures, counts, peak, configs)
    print(markdown)
    if write:
        C.write_result(
            "flops" + ("_quick" if quick else ""),
            markdown,
            {
                "meta": meta,
                "configs": [list(c[:3]) + [list(c[3])] for c in configs],
                "counts": counts,
                "peak": peak,
                "timings": timings,
                "scan": scan,
                "structures": structures,
                "rows": rows,
            },
        )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--fma-units", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=None, help="timed runs per row (3)")
    parser.add_argument(
        "--recount", action="store_true", help="rebuild the tables from results/flops.json"
    )
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.worker)
    else:
        main(quick=args.quick, fma_units=args.fma_units, recount=args.recount, repeats=args.repeats)
