"""Global settings for the suite: JAX's, as diffrax and equinox set them, and one machine
layout and one compilation cache for every test process.

- Two XLA host devices in every test process (each pytest-xdist worker, a plain
  `pytest` run, and the subprocesses they start unless a test asks otherwise), fixed
  here, before JAX creates its backends, so that no test depends on which test first
  started JAX. Two is what the command line itself chooses on this 2-core machine (one
  device per core, `jaxpend.cli._use_all_host_cores`), so an in-process CLI test runs
  the programs of a real run, and the sharded paths (a chunk split over devices,
  `simulate` splitting a batch) are covered without a subprocess.
- One persistent compilation cache per test session, shared by its workers and by the
  command lines they start (`JAXPEND_CACHE_DIR`, see `helpers.cli_env`): a program that
  two processes need is compiled once. The directory is new for each session (a fresh
  clone's run is what is measured, and no run depends on an earlier one) and removed at
  its end.
"""

import os
import re
import shutil
import tempfile

DEVICES = 2
_COUNT_FLAG = "--xla_force_host_platform_device_count"
_flags = re.sub(rf"{_COUNT_FLAG}=\S*", "", os.environ.get("XLA_FLAGS", "")).split()
os.environ["XLA_FLAGS"] = " ".join([*_flags, f"{_COUNT_FLAG}={DEVICES}"])
os.environ.pop("JAXPEND_HOST_DEVICES", None)  # the CLI's own override: XLA_FLAGS decides
os.environ.setdefault("JAX_PLATFORMS", "cpu")

# The session's cache: made by the first process to import this file (the xdist
# controller, or the only process), inherited by the workers through the environment.
_CACHE_VARIABLE = "JAXPEND_TEST_XLA_CACHE"
_OWNS_CACHE = _CACHE_VARIABLE not in os.environ
if _OWNS_CACHE:
    os.environ[_CACHE_VARIABLE] = tempfile.mkdtemp(prefix="jaxpend-tests-xla-")
XLA_CACHE = os.environ[_CACHE_VARIABLE]

import jax  # noqa: E402

import jaxpend  # noqa: E402, F401  (turns x64 on, as users get it)

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")
jax.config.update("jax_numpy_dtype_promotion", "strict")
# Every program, however quick to compile, as the command line caches them
# (`jaxpend.cli._compile_cache`): most of the suite's time is compilation.
jax.config.update("jax_compilation_cache_dir", XLA_CACHE)
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)

# Property tests are checked for correctness, not speed: on a shared 2-core machine a
# deadline would only make them flaky.
import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

settings.register_profile("jaxpend", deadline=None)
settings.load_profile("jaxpend")


# How `-n 2` (make test) shares the modules between its two workers. Each work unit runs
# whole on one worker (`--dist loadgroup`, pyproject.toml), so that its module-scoped
# fixtures run once and its tests share their compiled programs in memory. A unit is a
# module, or a group of modules that run the same programs (`_SHARED`): one after the
# other on one worker, the later ones find the programs in the session's cache, where
# the two halves of a group on two workers would both compile them at the same time.
# The units are handed out longest first (`--no-loadscope-reorder`), so that the
# workers finish on short modules at about the same time instead of one waiting for
# the other's last long unit.
_SHARED = {
    # The paper's programs (`jaxpend paper`, test_paper's fixture): the notebook makes
    # the same calls, and these modules' simulate, section and spectrum checks take them.
    "paper": (
        "test_tutorial.py",
        "test_paper.py",
        "test_models.py",
        "test_lyapunov.py",
        "test_reliability.py",
    ),
    # simulate's programs: the other three take test_runge_kutta's shapes.
    "simulate": (
        "test_solve.py",
        "test_fixed_steps.py",
        "test_runge_kutta.py",
        "test_unrolled_step.py",
    ),
    # The Duffing orbit search that starts the fold branches.
    "orbits": ("test_continuation.py", "test_orbits.py"),
    # The explorer's point, map and basins windows, asked through the API and the page.
    "explore": ("test_explore_api.py", "test_explore_browser.py", "test_explore_attractors.py"),
}
_GROUP_OF = {module: group for group, modules in _SHARED.items() for module in modules}

# The seconds of each module in a cold `-n 2` session on the 2-core machine (its tests'
# wall time, subprocesses included: `benchmarks/suite_compiles.py`), rounded; a group
# costs the sum of its modules. A module not listed counts as a short one (it goes
# last, in collection order); the list is a schedule, not a check: a stale entry only
# costs balance.
_MODULE_SECONDS = {
    "test_continuation.py": 50,
    "test_segments.py": 32,
    "test_same_bytes.py": 30,
    "test_engine.py": 28,
    "test_attractors.py": 28,
    "test_paper.py": 25,
    "test_kernel_schedule.py": 24,
    "test_solve.py": 24,
    "test_explore_browser.py": 23,
    "test_lyapunov.py": 22,
    "test_fixed_steps.py": 21,
    "test_models.py": 20,
    "test_tutorial.py": 20,
    "test_explore_api.py": 19,
    "test_orbits.py": 15,
    "test_distributed.py": 10,
    "test_startup.py": 14,
    "test_sweep.py": 14,
    "test_runge_kutta.py": 13,
    "test_cli_fuzz.py": 13,
    "test_cli_errors.py": 11,
    "test_model_properties.py": 10,
    "test_unrolled_step.py": 9,
    "test_labelled.py": 9,
    "test_robustness.py": 9,
    "test_reliability.py": 8,
}


def _unit(module: str) -> str:
    return _GROUP_OF.get(module, module)


def pytest_collection_modifyitems(config, items):
    seconds = {}
    for module, cost in _MODULE_SECONDS.items():
        seconds[_unit(module)] = seconds.get(_unit(module), 0) + cost
    units = {item: _unit(os.path.basename(str(item.path))) for item in items}
    for item, unit in units.items():
        item.add_marker(pytest.mark.xdist_group(unit))
    # Stable: each unit's own order, and the rest's, are kept (a group's modules in
    # collection order, alphabetical).
    items.sort(key=lambda item: -seconds.get(units[item], 0))


def pytest_unconfigure(config):
    if _OWNS_CACHE and not hasattr(config, "workerinput"):
        shutil.rmtree(XLA_CACHE, ignore_errors=True)


@pytest.fixture(scope="session", autouse=True)
def _the_layout_is_fixed():
    # The guard of the layout above: JAX started before this file (or XLA_FLAGS changed
    # by a test module at import) would show here as another device count.
    assert jax.local_device_count() == DEVICES, jax.devices()


@pytest.fixture
def cli():
    """`cli(argv)`: `jaxpend ARGV` run in this process (`helpers.run_cli`)."""
    from helpers import run_cli

    return run_cli


@pytest.fixture
def cli_process():
    """`cli_process(args, ...)`: `python -m jaxpend ARGS` as a subprocess, with this
    session's device layout and compilation cache (`helpers.run_cli_process`)."""
    from helpers import run_cli_process

    return run_cli_process
