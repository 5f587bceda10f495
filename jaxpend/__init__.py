"""jaxpend: a JAX-accelerated, vectorised explorer for periodically driven oscillators.

The public names below are imported on first use (PEP 562), so that `import jaxpend`
and the command line's help and argument checks cost no JAX import; the first use of
any of them imports what it needs. JAX's 64-bit mode is switched on here, before any
of it runs (see `_precision.py`).
"""

import importlib as _importlib
import os as _os
import sys as _sys


def _switch_on_x64() -> None:
    """float64 by default: JAX's x64 mode on unless JAXPEND_ENABLE_X64=0 (`_precision.py`).

    Before JAX is imported its environment variable is enough (JAX reads it when it is
    imported, which keeps this import free); once imported, its configuration is set."""
    if _os.environ.get("JAXPEND_ENABLE_X64", "1").strip().lower() in ("0", "false", "no"):
        return
    if "jax" in _sys.modules:
        _sys.modules["jax"].config.update("jax_enable_x64", True)
    else:
        _os.environ["JAX_ENABLE_X64"] = "1"


_switch_on_x64()

# Public name -> the module that defines it.
_EXPORTS = {
    "Basins": "_basins.basins",
    "basins": "_basins.basins",
    "bifurcation": "_engine.drivers",
    "DampedDrivenPendulum": "models",
    "detect_period": "_analysis.periods",
    "DrivenModel": "models",
    "Duffing": "models",
    "fast_sin": "_numerics.sin",
    "Grid": "_engine.grid",
    "Lyapunov": "_engine.observables",
    "lyapunov_map": "_engine.drivers",
    "LyapunovSpectrum": "_analysis.tangent_lyapunov",
    "Observable": "_engine.observables",
    "open_result": "_engine.result_files",
    "MissingExtraError": "_core.errors",
    "paper_lyapunov": "_analysis.paper_lyapunov",
    "PAPER_VALUES": "_engine.grid",
    "PaperLyapunov": "_analysis.paper_lyapunov",
    "ParametricPendulum": "models",
    "Period": "_engine.observables",
    "period_map": "_engine.drivers",
    "PRECISIONS": "_core.defaults",
    "rotation_number": "_analysis.periods",
    "run_sweep": "_engine.sweep",
    "Section": "_analysis.section",
    "simulate": "_integration.simulate",
    "Simulation": "_integration.simulate",
    "SpringOscillator": "models",
    "STATUS_NAMES": "_core.status",
    "stroboscope": "_analysis.section",
    "StroboscopicSamples": "_engine.observables",
    "Sweep": "_engine.result",
    "SweepKernel": "_engine.kernel",
    "SweepOptions": "_engine.settings",
    "SweepSettings": "_engine.settings",
    "SweepQuestion": "_engine.questions",
    "InputError": "_core.errors",
    "ConvergenceError": "_core.errors",
    "CheckpointError": "_core.errors",
    "JaxpendError": "_core.errors",
    "tangent_lyapunov": "_analysis.tangent_lyapunov",
    "two_trajectory_lyapunov": "_analysis.two_trajectory",
    "TwoTrajectoryLyapunov": "_analysis.two_trajectory",
    "VanDerPol": "models",
    "wrap_angle": "_integration.one_pass",
    # Attractors found, basin fractions, global continuation (docs/attractors.md).
    "Attractor": "_basins.attractor_result",
    "Attractors": "_basins.attractor_result",
    "AttractorSettings": "_basins.attractor_settings",
    "basins_fractions": "_basins.find_attractors",
    "Continuation": "_basins.continuation",
    "find_attractors": "_basins.find_attractors",
    "global_continuation": "_basins.continuation",
    # Basin measures on label grids (docs/attractors.md, "Basin measures").
    "basin_entropy": "_basins.entropy",
    "basin_measures": "_basins.measures",
    "basins_fractal_test": "_basins.fractal_test",
    "FractalTest": "_basins.fractal_test",
    "merge_counts": "_basins.wada",
    "MergeCounts": "_basins.wada",
    "uncertainty_exponent": "_basins.uncertainty",
    "UncertaintyExponent": "_basins.uncertainty",
    "wada_grid": "_basins.wada",
    "wada_grid_boxes": "_basins.wada",
    "wada_merge": "_basins.wada",
    "WadaGrid": "_basins.wada",
    # Periodic orbits, continuation, cascades (docs/orbits.md).
    "BifurcationEvent": "_orbits.branch",
    "Branch": "_orbits.branch",
    "Cascade": "_orbits.cascade",
    "cascade": "_orbits.cascade",
    "continue_orbit": "_orbits.continuation",
    "DoublingCurves": "_orbits.doubling_curves",
    "doubling_curves": "_orbits.doubling_curves",
    "find_orbits": "_orbits.search",
    "monodromy": "_orbits.shooting",
    "OrbitSearch": "_orbits.search",
    "PeriodicOrbit": "_orbits.search",
    "stroboscopic_map": "_orbits.shooting",
}

_SUBPACKAGES = ("models", "plot", "cli")

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        module = _importlib.import_module(f".{_EXPORTS[name]}", __name__)
        value = getattr(module, name)
        globals()[name] = value  # later lookups skip this function
        return value
    if name in _SUBPACKAGES:
        return _importlib.import_module(f".{name}", __name__)
    # The version is looked up on first use: importlib.metadata costs ~30 ms to import,
    # which every short run would pay (benchmarks/README.md, "levers").
    if name == "__version__":
        import importlib.metadata

        try:
            return importlib.metadata.version("jaxpend")
        except importlib.metadata.PackageNotFoundError:  # running from a source tree
            return "0.0.0"
    raise AttributeError(f"module 'jaxpend' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
