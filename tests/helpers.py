"""Shared references for the tests: scipy's DOP853 at tight tolerance."""

import numpy as np
from scipy.integrate import solve_ivp

PAPER = {"g": 10.0, "L": 10.0, "beta": 0.5, "A": 1.0, "omega": 2.0 / 3.0}


def pendulum_rhs(g=10.0, L=10.0, beta=0.5, A=1.0, omega=2.0 / 3.0):
    def rhs(t, y):
        return [y[1], -(g / L) * np.sin(y[0]) - beta * y[1] + A * np.sin(omega * t)]

    return rhs


def dop853(rhs, y0, t_eval, rtol=1e-12, atol=1e-12):
    """scipy DOP853 reference at the given times, shape (len(t_eval), 2)."""
    t_eval = np.asarray(t_eval, dtype=float)
    sol = solve_ivp(
        rhs,
        (0.0, float(t_eval[-1])),
        list(y0),
        method="DOP853",
        rtol=rtol,
        atol=atol,
        t_eval=t_eval,
    )
    assert sol.success, sol.message
    return sol.y.T
