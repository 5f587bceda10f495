"""pybasin's own case studies, run with pybasin's API (a Python >= 3.12 with pybasin,
torch and pybasin's jax extra; not jaxpend's interpreter). Called by
`attractors_pybasin.py`; prints one JSON line per case.

The cases are transcribed from pybasin's repository at commit 925877c (2026-03-15),
`case_studies/duffing_oscillator/setup_duffing_oscillator_system.py` and
`case_studies/pendulum/setup_pendulum_system.py` (the case studies are not in the
wheel): the same equations, sampler, JaxSolver settings, feature extractor, templates
and 1-NN classifier. Only the on-disk solution cache is off (`cache_dir=None`), so
that every run integrates.

    python3.12 benchmarks/_pybasin_cases.py duffing [n]
    python3.12 benchmarks/_pybasin_cases.py pendulum [n]
"""

import json
import sys
import time

START = time.perf_counter()

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from pybasin.basin_stability_estimator import BasinStabilityEstimator  # noqa: E402
from pybasin.sampler import UniformRandomSampler  # noqa: E402
from pybasin.solvers import JaxSolver  # noqa: E402
from pybasin.solvers.jax_ode_system import JaxODESystem  # noqa: E402
from pybasin.template_integrator import TemplateIntegrator  # noqa: E402
from pybasin.ts_torch.torch_feature_extractor import TorchFeatureExtractor  # noqa: E402
from sklearn.neighbors import KNeighborsClassifier  # noqa: E402


class DuffingJaxODE(JaxODESystem):
    """x'' = -delta x' - k3 x^3 + A cos t (pybasin's duffing_jax_ode.py)."""

    def ode(self, t, y, p):
        delta, k3, amplitude = p[0], p[1], p[2]
        return jnp.array([y[1], -delta * y[1] - k3 * y[0] ** 3 + amplitude * jnp.cos(t)])


class PendulumJaxODE(JaxODESystem):
    """theta'' = -alpha theta' + T - K sin theta (pybasin's pendulum_jax_ode.py)."""

    def ode(self, t, y, p):
        alpha, torque, k = p[0], p[1], p[2]
        return jnp.array([y[1], -alpha * y[1] + torque - k * jnp.sin(y[0])])


def duffing(n):
    params = {"delta": 0.08, "k3": 1, "A": 0.2}
    return dict(
        n=n,
        ode_system=DuffingJaxODE(params),
        sampler=UniformRandomSampler(min_limits=[-1, -0.5], max_limits=[1, 1], device="cpu"),
        solver=JaxSolver(
            t_span=(0, 1000),
            t_steps=5000,
            t_eval=(900.0, 1000.0),
            device="cpu",
            rtol=1e-8,
            atol=1e-6,
            cache_dir=None,
        ),
        feature_extractor=TorchFeatureExtractor(
            time_steady=900.0,
            normalize=False,
            features=None,
            features_per_state={0: {"maximum": None, "standard_deviation": None}},
        ),
        predictor=KNeighborsClassifier(n_neighbors=1),
        template_integrator=TemplateIntegrator(
            template_y0=[[-0.21, 0.02], [1.05, 0.77], [-0.67, 0.02], [-0.46, 0.30], [-0.43, 0.12]],
            labels=["y1", "y2", "y3", "y4", "y5"],
            ode_params=params,
        ),
    )


def pendulum(n):
    params = {"alpha": 0.1, "T": 0.5, "K": 1.0}
    shift = np.arcsin(params["T"] / params["K"])
    return dict(
        n=n,
        ode_system=PendulumJaxODE(params),
        sampler=UniformRandomSampler(
            min_limits=[-np.pi + shift, -10.0], max_limits=[np.pi + shift, 10.0], device="cpu"
        ),
        solver=JaxSolver(
            t_span=(0, 1000), t_steps=1000, device="cpu", rtol=1e-8, atol=1e-6, cache_dir=None
        ),
        feature_extractor=TorchFeatureExtractor(
            time_steady=950.0,
            features=None,
            features_per_state={1: {"log_delta": None}},
            normalize=False,
        ),
        predictor=KNeighborsClassifier(n_neighbors=1),
        template_integrator=TemplateIntegrator(
            template_y0=[[0.4, 0.0], [2.7, 0.0]], labels=["FP", "LC"], ode_params=params
        ),
    )


def main():
    case = sys.argv[1]
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 10000
    setup = {"duffing": duffing, "pendulum": pendulum}[case](n)
    imported = time.perf_counter() - START
    estimator = BasinStabilityEstimator(**setup, feature_selector=None, output_dir=None)
    result = estimator.run()
    print(
        json.dumps(
            {
                "case": case,
                "n": n,
                "fractions": {str(k): float(v) for k, v in result["basin_stability"].items()},
                "errors": {str(k): float(v["e_abs"]) for k, v in result["errors"].items()},
                "import_seconds": imported,
                "seconds": time.perf_counter() - START,
            }
        )
    )


if __name__ == "__main__":
    main()
