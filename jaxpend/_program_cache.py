"""Compiled programs kept on disk, so that a process start neither traces nor lowers.

JAX's persistent compilation cache (`_compile_cache.py`) saves XLA's compilation, but
an entry is found by the lowered program itself: every process still traces the
function to a jaxpr and lowers it to MLIR before it can look. For a short command that
is a large share of the run (`benchmarks/README.md`, "start-up"). This cache keys a
compiled program by what it is *built from* instead, so that a hit loads the
executable without tracing anything.

What the key holds, so that a stored program is only ever used for the very program
it is:

- the function (module and name) and a digest of every source file of jaxpend (the
  function, the models and the solvers it traces are all jaxpend's code);
- the versions of Python, jax, jaxlib, equinox and numpy; the backend (platform,
  its version, the devices' kinds and ids, the process's index and count) and, on a
  CPU, the processor's instruction-set flags (the executable is machine code for it);
- JAX's whole configuration and the environment variables that steer JAX, XLA and
  equinox;
- the arguments' structure (a model's class and fields), the shape and dtype of each
  array argument, and the value of every other argument.

Only calls it can key completely are cached: every array argument a numpy array or a
JAX array laid out by a named sharding (its layout is part of the key), every class
in the arguments jaxpend's own (a user's model or observable is code outside the
digest), every other value a number, string, dtype, sharding, None, or a tuple or one
of jaxpend's frozen dataclasses (solvers, sweep kernels) made of these. Anything else
runs through the caller's `jit` as before. A stored program is the same
XLA program `jit` compiles, so results are the same bits (tests/test_program_cache.py).

The directory is `programs/` inside the compilation cache's, and the cache is on only
where that one is (the command line, `_compile_cache.enable_compile_cache`). An entry
is a pickle holding an XLA executable: whoever can write to the user's cache directory
could run code as the user through either, as with JAX's own cache. Entries are
written atomically; an unreadable one, or one that fails when run, is removed (the
call then goes through `jit`); the oldest are removed beyond `_MAX_ENTRIES`. Whatever
fails here, a call is never worse off than under `jit` with JAX's cache alone.
"""

import dataclasses
import functools
import hashlib
import logging
import os
import pickle
import platform
import sys

import numpy as np

__all__ = ["call", "enable", "preload", "remember"]

_log = logging.getLogger(__name__)

_FORMAT = 1  # bump when the key or the entry's layout changes
_MAX_ENTRIES = 64
_STEERING_PREFIXES = ("JAX_", "XLA_", "EQX_", "TF_CPP_")
_PLAIN = (type(None), bool, int, float, str, np.dtype)

_directory: str | None = None
_loaded: dict = {}  # key -> compiled program, for calls after the first in a process
_preloading: dict = {}  # key -> Future of `_load(key)`, started by `preload`
_used: list = []  # the keys this process called, in order, for `remember`
_source_digest: str | None = None


def enable(directory: str | None) -> None:
    """Keep programs in `directory` (None: off)."""
    global _directory
    _directory = directory


def call(function, args: tuple, jitted):
    """`jitted(*args)`, where `jitted` is `function` under `jit`, but from a stored
    program when the call can be keyed (see the module docstring): loaded when stored,
    else compiled, stored and run.
    """
    if _directory is None:
        return jitted(*args)
    import equinox as eqx
    import jax

    dynamic, static = eqx.partition(args, eqx.is_array)
    leaves, treedef = jax.tree_util.tree_flatten(dynamic)
    key = _key(function, leaves, treedef, static)
    if key is None:
        return jitted(*args)
    if key not in _used:
        _used.append(key)
    program = _loaded.get(key)
    if program is not None:
        return program(leaves)
    preloading = _preloading.pop(key, None)
    program = preloading.result() if preloading is not None else _load(key)
    if program is not None:
        try:
            # A program read from disk proves itself once per process: its first run is
            # waited for here, where a failure can still fall back to `jit`.
            outputs = jax.block_until_ready(program(leaves))
        except Exception as error:  # noqa: BLE001 (a stored program that fails is dropped)
            _log.debug("program cache: stored program %s failed (%s)", key, error)
            _remove(_path(key))
            return jitted(*args)
        _loaded[key] = program
        return outputs

    def stored_program(leaves):
        return function(*eqx.combine(jax.tree_util.tree_unflatten(treedef, leaves), static))

    program, compiled_here = _compile(jax.jit(stored_program), leaves)
    if compiled_here:
        _store(key, program)
    _loaded[key] = program
    return program(leaves)


def preload(command: str) -> None:
    """Start reading, in a background thread, the programs that the last run of
    `command` used, so that loading them overlaps the imports and set-up that come
    before the first call (loading releases the GIL).

    Only a hint: `call` takes a preloaded program only under its own key, computed
    from the call's arguments, so a stale hint costs a wasted read, never a wrong
    program.
    """
    if _directory is None:
        return
    try:
        with open(_hint_path(command)) as file:
            keys = file.read().split()
    except OSError:
        return
    import concurrent.futures

    import jax

    jax.devices()  # the backend, before another thread deserializes for it
    loader = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="jaxpend-preload")
    for key in keys:
        if len(key) == 64 and key not in _preloading:
            _preloading[key] = loader.submit(_load, key)
    loader.shutdown(wait=False)


def remember(command: str) -> None:
    """Note the programs this process called, for `preload(command)` next time."""
    if _directory is None or not _used:
        return
    from ._io import write_text_atomic

    path, text = _hint_path(command), "\n".join(_used) + "\n"
    try:
        with open(path) as file:
            if file.read() == text:
                return  # as noted last time: no write (and no fsync) needed
    except OSError:
        pass
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        write_text_atomic(path, text)
    except OSError as error:
        _log.debug("program cache: could not note the programs of %s (%s)", command, error)


def _hint_path(command: str) -> str:
    name = hashlib.sha256(command.encode()).hexdigest()[:16]
    return os.path.join(_directory, "last", name)


def _compile(jitted, leaves):
    """`(program, compiled_here)`: `jitted` compiled for `leaves`, and whether XLA
    compiled it rather than JAX's persistent cache answering.

    An executable that JAX loaded from its own cache cannot be serialized again (with
    jax 0.10 on a CPU it loads, then fails at its first run: "Function ... not found"),
    so only a program XLA compiled here is stored; one from JAX's cache is run as it
    is, which is what every process did before this cache (JAX's monitoring events
    tell the two apart). The first process to compile a program stores it in both.
    """
    hits = _persistent_cache_hits()
    before = hits[0]
    program = jitted.lower(leaves).compile()
    return program, hits[0] == before


_hits: list | None = None


def _persistent_cache_hits() -> list:
    """[the number of hits on JAX's persistent cache in this process so far]."""
    global _hits
    if _hits is None:
        import jax.monitoring

        _hits = [0]

        def on_event(event, **kwargs):
            if event == "/jax/compilation_cache/cache_hits":
                _hits[0] += 1

        jax.monitoring.register_event_listener(on_event)
    return _hits


def _remove(path: str) -> None:
    try:
        os.remove(path)
    except OSError:
        pass


def _key(function, leaves, treedef, static) -> str | None:
    """The digest naming the program, or None when the call cannot be keyed."""
    import jax

    arrays = [_array_value(leaf) for leaf in leaves]
    if any(value is None for value in arrays):
        return None
    if not all(_own_class(cls) for cls in _node_classes(treedef)):
        return None
    statics = [_static_value(value) for value in jax.tree_util.tree_leaves(static)]
    if any(value is None for value in statics):
        return None
    parts = [
        _FORMAT,
        f"{function.__module__}.{function.__qualname__}",
        _sources(),
        _environment(),
        repr(treedef),
        repr(jax.tree_util.tree_structure(static)),
        statics,
        arrays,
    ]
    return hashlib.sha256(repr(parts).encode()).hexdigest()


def _array_value(leaf):
    """An array argument's shape, dtype and placement, or None where it has none this
    cache can name: a numpy array (on the host), or a JAX array laid out by a
    `NamedSharding` (the sweeps' chunks; a compiled program expects its inputs where
    they were when it was compiled)."""
    import jax

    if isinstance(leaf, np.ndarray):
        return ("host", leaf.shape, leaf.dtype.str)
    if isinstance(leaf, jax.Array) and isinstance(leaf.sharding, jax.sharding.NamedSharding):
        if isinstance(leaf, jax.core.Tracer) or not leaf.is_fully_addressable:
            return None
        return (
            "device",
            leaf.shape,
            leaf.dtype.str,
            bool(getattr(leaf, "weak_type", False)),
            _static_value(leaf.sharding),
        )
    return None


def _node_classes(treedef):
    data = treedef.node_data()
    if data is not None:
        yield data[0]
    for child in treedef.children():
        yield from _node_classes(child)


def _own_class(cls) -> bool:
    return cls in (tuple, list, dict, type(None)) or cls.__module__.split(".")[0] == "jaxpend"


def _static_value(value):
    """A complete description of a static argument, or None where there is none."""
    import jax

    if isinstance(value, _PLAIN):
        return (type(value).__name__, repr(value))
    if isinstance(value, jax.sharding.NamedSharding):
        mesh = value.mesh
        devices = [device.id for device in np.asarray(mesh.devices).reshape(-1)]
        return ("NamedSharding", mesh.shape_tuple, devices, repr(value.spec), value.memory_kind)
    if isinstance(value, tuple | list):
        parts = [_static_value(item) for item in value]
        return None if any(part is None for part in parts) else (type(value).__name__, parts)
    cls = type(value)
    if dataclasses.is_dataclass(value) and _own_class(cls) and cls.__hash__ is not None:
        # Every field, recursively: a field holding a user's object (an observable of
        # their own, a diffrax solver) is code outside the digest.
        fields = [
            (f.name, _static_value(getattr(value, f.name))) for f in dataclasses.fields(value)
        ]
        if any(field is None for _, field in fields):
            return None
        return (f"{cls.__module__}.{cls.__qualname__}", fields)
    return None


def _sources() -> str:
    """A digest of every source file of the package (read once per process)."""
    global _source_digest
    if _source_digest is None:
        root = os.path.dirname(os.path.abspath(__file__))
        digest = hashlib.sha256()
        for directory, subdirectories, files in sorted(os.walk(root)):
            subdirectories.sort()
            for name in sorted(files):
                if name.endswith(".py"):
                    path = os.path.join(directory, name)
                    digest.update(os.path.relpath(path, root).encode() + b"\0")
                    with open(path, "rb") as file:
                        digest.update(file.read())
        _source_digest = digest.hexdigest()
    return _source_digest


def _environment() -> list:
    import equinox
    import jax
    import jaxlib

    backend = jax.devices()[0].client
    return [
        sys.version,
        jax.__version__,
        jaxlib.__version__,
        equinox.__version__,
        np.__version__,
        backend.platform,
        backend.platform_version,
        [(device.id, device.device_kind) for device in jax.devices()],
        jax.process_index(),
        jax.process_count(),
        platform.machine(),
        _cpu_flags() if backend.platform == "cpu" else "",
        sorted((name, repr(value)) for name, value in jax.config.values.items()),
        sorted(
            (name, value)
            for name, value in os.environ.items()
            if name.startswith(_STEERING_PREFIXES)
        ),
    ]


@functools.cache
def _cpu_flags() -> str:
    """The processor's instruction-set flags (read once per process: they do not change)."""
    try:
        with open("/proc/cpuinfo") as file:
            for line in file:
                if line.startswith(("flags", "Features")):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def _path(key: str) -> str:
    return os.path.join(_directory, f"{key}.program")


def _load(key: str):
    from jax.experimental import serialize_executable

    path = _path(key)
    try:
        with open(path, "rb") as file:
            payload, in_tree, out_tree = pickle.load(file)
        program = serialize_executable.deserialize_and_load(payload, in_tree, out_tree)
    except FileNotFoundError:
        return None
    except Exception as error:  # noqa: BLE001 (any unreadable entry is compiled again)
        _log.debug("program cache: %s unreadable (%s); compiling again", path, error)
        _remove(path)
        return None
    try:
        os.utime(path)  # recently used: kept longest
    except OSError:
        pass
    return program


def _store(key: str, program) -> None:
    from jax.experimental import serialize_executable

    from ._io import write_bytes_atomic

    try:
        entry = pickle.dumps(serialize_executable.serialize(program))
        os.makedirs(_directory, exist_ok=True)
        write_bytes_atomic(_path(key), entry)
        _evict()
    except Exception as error:  # noqa: BLE001 (a cache that cannot write is only slower)
        _log.debug("program cache: could not store %s (%s)", key, error)


def _evict() -> None:
    entries = [
        os.path.join(_directory, name)
        for name in os.listdir(_directory)
        if name.endswith(".program")
    ]
    if len(entries) <= _MAX_ENTRIES:
        return
    entries.sort(key=os.path.getmtime)
    for path in entries[: len(entries) - _MAX_ENTRIES]:
        _remove(path)
