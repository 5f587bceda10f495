"""docs/figures/attractors_zoom.png: a fractal basin boundary, looked at closer.

The forced pendulum theta'' + 0.2 theta' + sin theta = 1.66 sin t (jaxpend's pendulum
with g = L = 1, beta = 0.2, A = 1.66, omega = 1; the literature's cos t drive is the
same system seen at another drive phase), whose three basins are Wada (Wagemakers,
Daza, Sanjuan 2021, Fig. 2a): `find_attractors` over theta0 in [-pi, pi), v0 in [-4, 4],
and again over a box 1/16 as wide around a stretch of boundary, each at its own
resolution, coloured alike.

    python docs/attractor_zoom.py docs/figures/attractors_zoom.png [N]
"""

import sys

import numpy as np

import jaxpend
from jaxpend.plot._attractors import plot_attractor_basins


def main(path, n=256):
    model = jaxpend.DampedDrivenPendulum(g=1.0, L=1.0, beta=0.2, A=1.66, omega=1.0)
    full = jaxpend.find_attractors(
        model, theta0=np.linspace(-np.pi, np.pi, n, endpoint=False), v0=np.linspace(-4, 4, n)
    )
    centre, half = (-1.6, 1.2), (np.pi / 16, 0.25)
    zoom = jaxpend.find_attractors(
        model,
        theta0=np.linspace(centre[0] - half[0], centre[0] + half[0], n),
        v0=np.linspace(centre[1] - half[1], centre[1] + half[1], n),
    )
    plot_attractor_basins(full, path, zoom=zoom)
    print("\n".join(full.describe()))


if __name__ == "__main__":
    main(sys.argv[1], *(int(a) for a in sys.argv[2:]))
