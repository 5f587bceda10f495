"""A pytest plugin for `suite_compiles.py`: the seconds each test spends in JAX's
tracing, lowering and XLA compilation, and each compiled program's name and seconds.

Loaded with `-p _suite_probe` (benchmarks/ on PYTHONPATH). Each test process (each
xdist worker, or the only process) writes `<JAXPEND_SUITE_PROBE>/<worker>.json` at its
end. XLA's compile event wraps the persistent cache's lookup, so a program read from the
cache shows as a short "compile"; `compile_time_saved_sec` is what the cache saved.
"""

import collections
import json
import os
import time

import pytest

_test = {"id": None}
_per_test = collections.defaultdict(collections.Counter)
_programs = []


def _listener(event, duration, **keywords):
    name = event.rsplit("/", 1)[-1]
    _per_test[_test["id"]][name] += duration
    if name == "backend_compile_duration":
        _programs.append((_test["id"], keywords.get("fun_name"), duration))


def pytest_configure(config):
    from jax._src import monitoring

    monitoring.register_event_duration_secs_listener(_listener)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    _test["id"] = item.nodeid
    started = time.perf_counter()
    yield
    _per_test[item.nodeid]["wall"] += time.perf_counter() - started
    _test["id"] = None


def pytest_unconfigure(config):
    directory = os.environ.get("JAXPEND_SUITE_PROBE")
    if not directory:
        return
    worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
    per_test = {test: dict(seconds) for test, seconds in _per_test.items() if test}
    with open(os.path.join(directory, f"{worker}.json"), "w") as file:
        json.dump({"per_test": per_test, "programs": _programs}, file)
