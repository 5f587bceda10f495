"""XLA:CPU options that jaxpend reads or sets, without importing JAX.

XLA reads `XLA_FLAGS` once, when JAX starts its CPU backend, so whoever sets an option
must do it before that: the command line does (`jaxpend.cli`), the library never does
(it would change how every program of the user's process runs).

`HOISTED_LOOPS_FLAG` raises `xla_cpu_small_while_loop_byte_threshold` (XLA:CPU's
SmallWhileLoopHoistingPass; 1 kB by default): a while loop whose iterations touch fewer
bytes than the threshold is compiled into one kernel that runs on one thread, with no
dispatch between the kernels of its body and no split of them over XLA's intra-op
threads. With one host device per core that is what the pass wants: each device keeps
to its own core and its blocks of members stay in cache (`_integration/blocks.py`;
docs/design.md section 6 has the measurements). It changes no bit of a sweep or any
pass over 8 members or more (tests/test_kernel_schedule.py), but it does change the
last bits of programs over one or a few members (XLA compiles those to other code):
`simulate` of one trajectory, `lyapunov` at one point, an orbit's multipliers. So the
command line sets it only when asked (JAXPEND_HOISTED_LOOPS=1).
"""

__all__ = ["HOISTED_LOOPS_FLAG", "loops_hoisted"]

_HOISTING_OPTION = "xla_cpu_small_while_loop_byte_threshold"
_DEFAULT_THRESHOLD = 1024
HOISTED_LOOPS_FLAG = f"--xla_backend_extra_options={_HOISTING_OPTION}=1000000000"


def loops_hoisted(xla_flags: str | None = None) -> bool:
    """Whether XLA compiles loops into single kernels in this process: the hoisting
    option set above its 1 kB default in `xla_flags` (default: the environment's
    `XLA_FLAGS`)."""
    import os

    flags = os.environ.get("XLA_FLAGS", "") if xla_flags is None else xla_flags
    for word in flags.split():
        if word.startswith("--xla_backend_extra_options="):
            for entry in word.partition("=")[2].split(","):
                key, _, value = entry.partition("=")
                if key == _HOISTING_OPTION:
                    try:
                        return int(value) > _DEFAULT_THRESHOLD
                    except ValueError:
                        return False
    return False
