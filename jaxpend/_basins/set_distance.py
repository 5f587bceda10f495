"""Distances between attractors' section sets, angles compared modulo 2 pi.

An attractor's set is its section points (`Attractor.points`: a cycle's p points, or
up to 512 samples of a non-periodic attractor). Two distances, as StateSpaceSets.jl
defines them for Attractors.jl's matching:

- `hausdorff(a, b)`: max over both sets of the distance from a point to the nearest
  point of the other set (brute force: sets here have at most 512 points);
- `centroid(a, b)`: the distance between the sets' means (angles: circular means),
  Attractors.jl's default, cheaper and blind to shape.

Points are (m, n) arrays; the metric is Euclidean with each angle's difference wrapped
to [-pi, pi). Any callable `f(a, b, angles) -> float` can replace them in
`global_continuation`.
"""

import numpy as np

__all__ = ["hausdorff", "centroid", "pairwise"]


def pairwise(a: np.ndarray, b: np.ndarray, angles=()) -> np.ndarray:
    """Euclidean distances (m, k) between points a (m, n) and b (k, n), angles wrapped."""
    a = np.asarray(a, float).reshape(-1, np.shape(a)[-1])
    b = np.asarray(b, float).reshape(-1, np.shape(b)[-1])
    d = a[:, None, :] - b[None, :, :]
    for c in angles:
        d[..., c] = np.mod(d[..., c] + np.pi, 2 * np.pi) - np.pi
    return np.sqrt(np.sum(d * d, axis=-1))


def hausdorff(a, b, angles=()) -> float:
    """The Hausdorff distance between two point sets (module docstring)."""
    d = pairwise(a, b, angles)
    return float(max(d.min(axis=1).max(), d.min(axis=0).max()))


def _mean(points, angles):
    points = np.asarray(points, float)
    mean = points.mean(axis=0)
    for c in angles:
        mean[c] = np.arctan2(np.sin(points[:, c]).mean(), np.cos(points[:, c]).mean())
    return mean


def centroid(a, b, angles=()) -> float:
    """The distance between the means of two point sets (module docstring)."""
    return float(pairwise(_mean(a, angles)[None], _mean(b, angles)[None], angles)[0, 0])
