"""The loop a performance-minded user writes instead of jaxpend: classic RK4, numba.

One `prange` over the batch (numba's parallel loop over all cores), a fixed step
dt = T / steps_per_period with T = 2 pi / omega, and the final state only. The drive
term is evaluated at the stage times like the rest of the right-hand side. `cache=True`
keeps the compiled machine code on disk, so a second process does not recompile.
"""

import math

import numba
import numpy as np


@numba.njit(cache=True, fastmath=False)
def _rhs(t, theta, v, g_over_L, beta, A, omega):
    return v, -g_over_L * math.sin(theta) - beta * v + A * math.sin(omega * t)


@numba.njit(parallel=True, cache=True, fastmath=False)
def rk4_final_state(A, theta0, v0, t1, dt, g_over_L, beta, omega):
    """theta(t1), v(t1) for each amplitude in `A` (1-D), RK4 with step `dt`.

    The last step is shortened so that it ends on t1 exactly.
    """
    n = A.shape[0]
    theta_out = np.empty(n)
    v_out = np.empty(n)
    n_full = int(math.floor(t1 / dt))
    last = t1 - n_full * dt
    for i in numba.prange(n):
        a = A[i]
        th = theta0
        v = v0
        for j in range(n_full + 1):
            h = dt if j < n_full else last
            if h <= 0.0:
                break
            t = j * dt
            k1t, k1v = _rhs(t, th, v, g_over_L, beta, a, omega)
            k2t, k2v = _rhs(
                t + 0.5 * h, th + 0.5 * h * k1t, v + 0.5 * h * k1v, g_over_L, beta, a, omega
            )
            k3t, k3v = _rhs(
                t + 0.5 * h, th + 0.5 * h * k2t, v + 0.5 * h * k2v, g_over_L, beta, a, omega
            )
            k4t, k4v = _rhs(t + h, th + h * k3t, v + h * k3v, g_over_L, beta, a, omega)
            th = th + h / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
            v = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        theta_out[i] = th
        v_out[i] = v
    return theta_out, v_out


def final_state(
    A, *, steps_per_period, t1=200.0, theta0=0.5, v0=0.0, g=10.0, L=10.0, beta=0.5, omega=2.0 / 3.0
):
    """(N, 2) final states for the amplitudes `A`, RK4 at `steps_per_period` steps."""
    A = np.ascontiguousarray(np.asarray(A, dtype=np.float64).reshape(-1))
    dt = (2.0 * math.pi / omega) / steps_per_period
    theta, v = rk4_final_state(A, theta0, v0, t1, dt, g / L, beta, omega)
    return np.stack([theta, v], axis=-1)


@numba.njit(parallel=True, cache=True, fastmath=False)
def rk4_lyapunov(A, theta0, v0, transient, periods, steps_per_period, g_over_L, beta, omega):
    """Largest Lyapunov exponent per amplitude: RK4 on the state and one tangent vector.

    The tangent obeys the variational equation (Jacobian written out by hand:
    d(dv)/dt = -(g/L) cos(theta) dtheta - beta dv); it is renormalised once per drive
    period and the logs of its growth are averaged over `periods` periods after
    `transient` periods of the state alone. Returns lambda_1 in 1/s.
    """
    n = A.shape[0]
    out = np.empty(n)
    T = 2.0 * math.pi / omega
    h = T / steps_per_period
    for i in numba.prange(n):
        a = A[i]
        th, v = theta0, v0
        dth, dv = 1.0, 0.0
        total = 0.0
        for k in range(transient + periods):
            for j in range(steps_per_period):
                t = (k * steps_per_period + j) * h
                k1t, k1v = _rhs(t, th, v, g_over_L, beta, a, omega)
                l1t, l1v = dv, -g_over_L * math.cos(th) * dth - beta * dv
                th2, v2 = th + 0.5 * h * k1t, v + 0.5 * h * k1v
                d2t, d2v = dth + 0.5 * h * l1t, dv + 0.5 * h * l1v
                k2t, k2v = _rhs(t + 0.5 * h, th2, v2, g_over_L, beta, a, omega)
                l2t, l2v = d2v, -g_over_L * math.cos(th2) * d2t - beta * d2v
                th3, v3 = th + 0.5 * h * k2t, v + 0.5 * h * k2v
                d3t, d3v = dth + 0.5 * h * l2t, dv + 0.5 * h * l2v
                k3t, k3v = _rhs(t + 0.5 * h, th3, v3, g_over_L, beta, a, omega)
                l3t, l3v = d3v, -g_over_L * math.cos(th3) * d3t - beta * d3v
                th4, v4 = th + h * k3t, v + h * k3v
                d4t, d4v = dth + h * l3t, dv + h * l3v
                k4t, k4v = _rhs(t + h, th4, v4, g_over_L, beta, a, omega)
                l4t, l4v = d4v, -g_over_L * math.cos(th4) * d4t - beta * d4v
                th = th + h / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
                v = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
                dth = dth + h / 6.0 * (l1t + 2.0 * l2t + 2.0 * l3t + l4t)
                dv = dv + h / 6.0 * (l1v + 2.0 * l2v + 2.0 * l3v + l4v)
            norm = math.sqrt(dth * dth + dv * dv)
            if k >= transient:
                total += math.log(norm)
            dth, dv = dth / norm, dv / norm
        out[i] = total / (periods * T)
    return out
