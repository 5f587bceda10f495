"""The XLA flags the command line sets before JAX starts (`jaxpend.cli.host_device_flags`):
one host device per core, the user's own choices kept, hoisted loops only when asked
(they change the last bits of single-member programs: docs/design.md, section 6)."""

from jaxpend._core.xla_flags import HOISTED_LOOPS_FLAG, loops_hoisted
from jaxpend.cli import host_device_flags

DEVICES = "--xla_force_host_platform_device_count"


def test_one_device_per_core_and_no_hoisting_by_default():
    flags = host_device_flags({}, cores=4)
    assert flags == f"{DEVICES}=4"
    assert not loops_hoisted(flags)


def test_the_users_choices_win():
    assert host_device_flags({"XLA_FLAGS": f"{DEVICES}=3"}, cores=4) is None
    assert host_device_flags({"JAXPEND_HOST_DEVICES": "1"}, cores=4) is None
    assert host_device_flags({"JAXPEND_HOST_DEVICES": "0"}, cores=4) is None
    assert host_device_flags({"JAXPEND_HOST_DEVICES": "2"}, cores=16) == f"{DEVICES}=2"
    assert host_device_flags({}, cores=1) is None
    kept = host_device_flags({"XLA_FLAGS": "--xla_cpu_enable_fast_math=false"}, cores=2)
    assert kept == f"--xla_cpu_enable_fast_math=false {DEVICES}=2"


def test_hoisted_loops_only_when_asked():
    flags = host_device_flags({"JAXPEND_HOISTED_LOOPS": "1"}, cores=2)
    assert flags == f"{DEVICES}=2 {HOISTED_LOOPS_FLAG}" and loops_hoisted(flags)
    own = "--xla_backend_extra_options=xla_cpu_small_while_loop_byte_threshold=4096"
    flags = host_device_flags({"JAXPEND_HOISTED_LOOPS": "1", "XLA_FLAGS": own}, cores=2)
    assert flags == f"{own} {DEVICES}=2"  # the user's backend options, not ours
    assert loops_hoisted(flags)  # 4096 > XLA's 1 kB default
