"""Question: does XLA's hoisted-loops option (`jaxpend/_core/xla_flags.py`) change any
result of the command line? Each command runs on 2 host devices with and without
`HOISTED_LOOPS_FLAG` (fresh processes, no compile cache) and its npz arrays are
compared bit for bit; docs/design.md, section 6, quotes the outcome.

Run: `.venv/bin/python benchmarks/hoisted_loops_bits.py` (about 3 min on 2 cores).
"""

import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from jaxpend._core.xla_flags import HOISTED_LOOPS_FLAG

PY = sys.executable
DEV = "--xla_force_host_platform_device_count=2"
COMMANDS = [
    ["simulate", "--t1", "60", "--n-save", "50"],
    ["simulate", "--A", "1.3:1.5:16", "--t1", "60", "--n-save", "50"],
    ["bifurcation", "--A", "1.3:1.5:40", "--transient", "50", "--samples", "32", "--quiet"],
    [
        "period-map",
        "--A",
        "1.3:1.5:12",
        "--omega",
        "0.6:0.7:6",
        "--transient",
        "50",
        "--samples",
        "32",
        "--quiet",
    ],
    [
        "basins",
        "--theta0",
        "-3:3:20",
        "--v0",
        "-2:2:20",
        "--transient",
        "50",
        "--samples",
        "32",
        "--quiet",
    ],
    ["lyapunov", "--A", "1.5", "--periods", "60", "--transient", "20"],
    ["lyapunov", "--A", "1.5", "--method", "two-trajectory", "--transient", "20"],
    [
        "lyapunov-map",
        "--A",
        "1.3:1.5:8",
        "--omega",
        "0.6:0.7:3",
        "--periods",
        "50",
        "--samples",
        "50",
        "--transient",
        "20",
        "--quiet",
    ],
    ["orbits", "--A", "1.35", "--max-period", "2", "--seeds", "32"],
    ["continue", "--A", "1.40:1.44", "--max-points", "20"],
    ["cascade", "--A", "1.40:1.48", "--levels", "2"],
    ["attractors", "--A", "1.35", "--theta0", "-3:3:24", "--v0", "-2:2:24", "--quiet"],
    [
        "attractors",
        "--model",
        "duffing",
        "--delta",
        "0.08",
        "--alpha",
        "0",
        "--beta",
        "1",
        "--gamma",
        "0.2",
        "--omega",
        "1",
        "--x0",
        "-1:1",
        "--v0",
        "-0.5:1",
        "--samples",
        "300",
        "--quiet",
    ],
]
tmp = tempfile.mkdtemp()
bad = 0
for i, cmd in enumerate(COMMANDS):
    outs = []
    for tag, flags in (("plain", DEV), ("hoisted", f"{DEV} {HOISTED_LOOPS_FLAG}")):
        out = os.path.join(tmp, f"{tag}-{i}.npz")
        env = dict(os.environ, XLA_FLAGS=flags, JAXPEND_CACHE_DIR="off", JAX_PLATFORMS="cpu")
        done = subprocess.run(
            [PY, "-m", "jaxpend", *cmd, "--out", out],
            env=env,
            cwd=sys.path[0],
            capture_output=True,
            text=True,
            timeout=900,
        )
        outs.append((done, out))
    (a, ao), (b, bo) = outs
    if a.returncode != b.returncode or a.returncode:
        print("STATUS", cmd[0], a.returncode, b.returncode, a.stderr[-300:], b.stderr[-300:])
        bad += 1
        continue
    A, B = np.load(ao), np.load(bo)
    diffs = [
        k
        for k in A.files
        if k not in B.files or not np.array_equal(A[k], B[k], equal_nan=A[k].dtype.kind in "fc")
    ]
    print("OK  " if not diffs else "DIFF", " ".join(cmd[:3]), diffs, flush=True)
    bad += bool(diffs)
print("bad", bad)
