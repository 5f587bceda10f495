"""`find_orbits`: every periodic orbit up to a period, by Newton's method from many seeds.

Newton runs on the shooting residual (`shooting.py`) from many seeds at once (vmapped,
every member independent) for p = 1..max_period, and the solutions are deduplicated:
the p points of one orbit are one orbit, and a fixed point of P^p whose minimal period
is q < p is reported once, as period q.
"""

import dataclasses
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._core.errors import InputError
from .._integration.stepping import (
    DEFAULT_SOLVER,
    DEFAULT_STEPS_PER_PERIOD,
)
from ..models._base import state_names_of
from .shooting import (
    TWO_PI,
    _check_scalar_model,
    _residual,
    _transient,
    angle_mask,
    batched_solve,
    bucket,
    monodromy,
    orbit_points,
    pad_rows,
    require_float64,
    value_and_jacobian,
)

__all__ = ["PeriodicOrbit", "OrbitSearch", "find_orbits"]


def _newton_fixed_point(model, y0, periods, tol, max_iter, max_step, solver, steps, t0):
    """Newton on F(y) = 0 for a batch y0 (n, m); returns (y, residual, converged, winding).

    Each step is cut to `max_step` (inf-norm) so that a seed far from any orbit wanders
    instead of jumping to a far-away, meaningless state; a member that becomes
    non-finite stops and reports not converged. A member stops once its residual is
    below `tol`; the loop ends when every member stopped or after `max_iter` steps.
    Members never mix: each one's step depends on its own state only.
    """

    def residual(y):
        return _residual(model, y, periods, solver, steps, t0)[0]

    def cond(carry):
        _, it, done = carry
        return (it < max_iter) & ~jnp.all(done)

    def body(carry):
        y, it, done = carry
        value, jac = value_and_jacobian(residual, y)
        norm = jnp.max(jnp.abs(value), axis=0)
        step = batched_solve(jac, -value)
        size = jnp.max(jnp.abs(step), axis=0)
        step = step * jnp.minimum(1.0, max_step / size)[None]
        finite = jnp.isfinite(norm) & jnp.all(jnp.isfinite(step), axis=0)
        stop = done | (norm <= tol) | ~finite
        return jnp.where(stop[None], y, y + step), it + 1, stop

    done = jnp.zeros(y0.shape[1:], bool)
    y, _, _ = jax.lax.while_loop(cond, body, (y0, jnp.asarray(0), done))
    value, winding = _residual(model, y, periods, solver, steps, t0)
    norm = jnp.max(jnp.abs(value), axis=0)
    return y, norm, norm <= tol, winding


@eqx.filter_jit
def _batched_newton(model, seeds, periods, tol, max_iter, max_step, solver, steps, t0):
    """Newton from seeds (m, n) for one period p (traced: one program for every p)."""
    y, norm, ok, winding = _newton_fixed_point(
        model, seeds.T, periods, tol, max_iter, max_step, solver, steps, t0
    )
    return y.T, norm, ok, winding.T


@eqx.filter_jit
def _refine(model, ys, periods, tol, max_iter, max_step, solver, steps, t0):
    """Newton at each member's own period p (m,), then D P^p, winding and residual."""

    def one(y, p):
        y, norm, ok, winding = _newton_fixed_point(
            model, y, p, tol, max_iter, max_step, solver, steps, t0
        )
        jac = monodromy(model, y, p, solver=solver, steps_per_period=steps, t0=t0)
        return y, norm, ok, winding, jac

    return jax.vmap(one)(ys, periods)


@dataclasses.dataclass(frozen=True)
class PeriodicOrbit:
    """One periodic orbit of the stroboscopic map.

    - `period`: minimal period p, in drive periods.
    - `winding`: whole turns of each angle component over the p periods (one entry per
      angle, empty for a model without angles); non-zero for a rotating orbit.
    - `state`: the state at t0 of the orbit's canonical point (the lexicographically
      smallest of its p points, angles wrapped to [-pi, pi)), shape (n,).
    - `points`: the p states at t0 + kT, k = 0..p-1, starting from `state`, (p, n).
    - `multipliers`: the Floquet multipliers, eigenvalues of D P^p, complex (n,),
      sorted by decreasing modulus.
    - `stable`: every multiplier strictly inside the unit circle.
    - `residual`: max |P^p(y) - y - 2 pi w| at `state`.
    """

    period: int
    winding: tuple[int, ...]
    state: np.ndarray
    points: np.ndarray
    multipliers: np.ndarray
    stable: bool
    residual: float

    def to_json(self) -> dict:
        """The orbit as the CLI prints it: multipliers as [real, imag] pairs."""
        winding = self.winding[0] if len(self.winding) == 1 else list(self.winding)
        if not self.winding:
            winding = 0
        return {
            "period": int(self.period),
            "winding": winding,
            "state": [float(x) for x in self.state],
            "multipliers": [[float(m.real), float(m.imag)] for m in self.multipliers],
            "stable": bool(self.stable),
        }


@dataclasses.dataclass(frozen=True)
class OrbitSearch:
    """What `find_orbits` found.

    - `orbits`: the distinct orbits, sorted by period, then winding, then state.
    - `seeds`: how many seeds Newton started from (for each period).
    - `converged`: how many Newton runs converged, per period 1..max_period.
    - `complete`: False when no orbit was found (then `message` says where it looked).
    - `message`: a one-line summary.
    """

    orbits: tuple[PeriodicOrbit, ...]
    seeds: int
    converged: tuple[int, ...]
    complete: bool
    message: str
    provenance: dict = dataclasses.field(default_factory=dict)

    def to_json(self) -> dict:
        return {"orbits": [orbit.to_json() for orbit in self.orbits], "message": self.message}

    def arrays(self) -> dict:
        """The orbits as the npz `jaxpend orbits` writes (one row per orbit), with the
        Dataset's description."""
        from .._core.labelled import attach
        from .labels import search_labels

        k, n = len(self.orbits), len(self.provenance.get("state_names", ())) or None
        if n is None:
            n = len(self.orbits[0].state) if k else 0
        windings = [o.winding for o in self.orbits]
        width = max((len(w) for w in windings), default=0)
        out = {
            "period": np.array([o.period for o in self.orbits], np.int32),
            "winding": np.array(windings, np.int32).reshape(k, width),
            "state": np.array([o.state for o in self.orbits], float).reshape(k, n),
            "multipliers": np.array([o.multipliers for o in self.orbits], complex).reshape(k, n),
            "stable": np.array([o.stable for o in self.orbits], bool),
            "message": np.array(self.message),
        }
        return attach(out, search_labels(self))

    def to_xarray(self):
        """The orbits as an `xarray.Dataset` along `orbit`.

        **Raises:** `MissingExtraError` without the extra `jaxpend[xarray]`.
        """
        from .._core.labelled import to_dataset

        return to_dataset(self.arrays())


def _seed_grid(model, count, transient, solver, steps, t0):
    """About `count` states on a grid, plus where each lands after `transient` periods.

    Angles span [-pi, pi); other components span the range visited by the attractors
    of a first short run from a coarse grid (enlarged by half, at least +-1), since a
    model does not declare the scale of its velocities.
    """
    names = state_names_of(model)
    n, mask = len(names), angle_mask(model)
    initial = np.asarray(getattr(model, "initial_state", ()) or np.zeros(n), float)
    coarse = _grid(mask, np.minimum(initial - 3.0, -3.0), np.maximum(initial + 3.0, 3.0), 64)
    landed = np.asarray(_transient(model, jnp.asarray(coarse), 50, solver, steps, t0))
    landed = landed[np.all(np.isfinite(landed), axis=1)]
    if landed.size:
        low, high = landed.min(axis=0), landed.max(axis=0)
    else:
        low, high = np.full(n, -1.0), np.full(n, 1.0)
    centre, half = (low + high) / 2, np.maximum((high - low) * 0.75, 1.0)
    grid = _grid(mask, centre - half, centre + half, max(count // 2, 1))
    attractors = np.asarray(_transient(model, jnp.asarray(grid), transient, solver, steps, t0))
    seeds = np.concatenate([grid, attractors])
    return seeds[np.all(np.isfinite(seeds), axis=1)]


def _grid(mask, low, high, count):
    n = len(mask)
    per_axis = max(2, round(count ** (1.0 / n)))
    axes = []
    for i in range(n):
        if mask[i]:
            axes.append(np.linspace(-math.pi, math.pi, per_axis, endpoint=False))
        else:
            axes.append(np.linspace(low[i], high[i], per_axis))
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def _angle_distance(a, b, mask):
    delta = a - b
    delta = np.where(mask, np.mod(delta + math.pi, TWO_PI) - math.pi, delta)
    return np.max(np.abs(delta), axis=-1)


def find_orbits(
    model,
    max_period: int = 8,
    *,
    seeds=1000,
    transient: int = 100,
    t0: float = 0.0,
    tol: float = 1e-9,
    same_tol: float = 1e-6,
    max_iter: int = 20,
    max_step: float = 0.5,
    solver=DEFAULT_SOLVER,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    precision: str = "float64",
) -> OrbitSearch:
    """Every periodic orbit of period 1..max_period that Newton's method finds from seeds.

    **Arguments:**

    - `model`: a driven model with scalar parameters (e.g. `DampedDrivenPendulum(A=1.45)`).
    - `max_period`: the largest period searched, in drive periods (default 8).
    - `seeds`: a number of seeds (default 1000: half on a grid over the state space,
      half where those land after `transient` periods, on the attractors), or an
      array of states, shape (m, n).
    - `transient`: periods run from the grid to reach the attractors (default 100).
    - `t0`: the drive phase of the section, a time in seconds (default 0).
    - `tol`: Newton stops when max |F| <= tol (default 1e-9: the residual floor of P^8 is
      rounding amplified by the unstable multiplier, ~1e-12 for |mu| ~ 1e4).
    - `same_tol`: two points closer than this (max norm, angles mod 2 pi) are one point
      (default 1e-6, far above Newton's accuracy, far below the spacing of distinct
      orbits away from a bifurcation).
    - `max_iter`, `max_step`: Newton iterations per seed (default 20) and the largest
      step, inf-norm (default 0.5); a seed that has not converged after 20 steps
      is almost always wandering, and each step costs a jvp of P^p per component.
    - `solver`, `steps_per_period`: the fixed-step method (default Dopri8, 32 steps).
    - `precision`: "float64" only; "float32" is refused.

    **Returns:** an `OrbitSearch`; `complete` is False and `message` says so when no
    orbit converged.

    **Raises:** `ValueError` for bad arguments, float32, or a model with array parameters.
    """
    require_float64(precision, "find_orbits")
    if int(max_period) != max_period or max_period < 1:
        raise InputError(f"max_period must be an integer >= 1, got {max_period!r}")
    for name, value in (("tol", tol), ("same_tol", same_tol), ("max_step", max_step)):
        if not (value > 0 and math.isfinite(value)):
            raise InputError(f"{name} must be a finite number > 0, got {value!r}")
    if int(max_iter) != max_iter or max_iter < 1:
        raise InputError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    if int(transient) != transient or transient < 0:
        raise InputError(f"transient must be an integer >= 0, got {transient!r}")
    model = _check_scalar_model(model, "find_orbits")
    n, mask = len(state_names_of(model)), angle_mask(model)
    if isinstance(seeds, int | np.integer) and not isinstance(seeds, bool):
        if seeds < 1:
            raise InputError(f"seeds must be >= 1 or an array of shape (m, {n}), got {seeds}")
        seed_states = _seed_grid(model, int(seeds), int(transient), solver, steps_per_period, t0)
    else:
        seed_states = np.asarray(seeds, float)
        if seed_states.ndim == 1 and seed_states.shape == (n,):
            seed_states = seed_states[None]
        if seed_states.ndim != 2 or seed_states.shape[1] != n or not seed_states.size:
            raise InputError(
                f"seeds must be a count or an array of shape (m, {n}), got shape "
                f"{seed_states.shape}"
            )
        if not np.all(np.isfinite(seed_states)):
            raise InputError("seeds must be finite, got a non-finite state")
    m = len(seed_states)
    seeds_j = jnp.asarray(pad_rows(seed_states, bucket(m)))
    found_y, found_p, converged = [], [], []
    for p in range(1, int(max_period) + 1):
        y, _, ok, _ = _batched_newton(
            model,
            seeds_j,
            jnp.asarray(p),
            jnp.asarray(tol),
            jnp.asarray(int(max_iter)),
            jnp.asarray(max_step),
            solver,
            steps_per_period,
            t0,
        )
        ok = np.asarray(ok)[:m]
        converged.append(int(ok.sum()))
        found_y.append(np.asarray(y)[:m][ok])
        found_p.append(np.full(int(ok.sum()), p))
    ys, ps = np.concatenate(found_y), np.concatenate(found_p)
    orbits = _distinct_orbits(
        model, ys, ps, int(max_period), mask, tol, same_tol, solver, steps_per_period, t0
    )
    where = f"at {_describe(model)}"
    if not orbits:
        message = (
            f"no periodic orbit of period <= {max_period} found {where}: Newton converged "
            f"from none of {len(seed_states)} seeds"
        )
    else:
        counts = {}
        for orbit in orbits:
            counts[orbit.period] = counts.get(orbit.period, 0) + 1
        summary = ", ".join(f"{c} of period {p}" for p, c in sorted(counts.items()))
        stable = sum(o.stable for o in orbits)
        message = f"{len(orbits)} orbits ({summary}; {stable} stable) {where}"
    from .labels import provenance

    return OrbitSearch(
        orbits=tuple(orbits),
        seeds=len(seed_states),
        converged=tuple(converged),
        complete=bool(orbits),
        message=message,
        provenance=provenance(
            model,
            solver=solver,
            steps_per_period=steps_per_period,
            max_period=int(max_period),
            transient=int(transient),
            tol=tol,
        ),
    )


def _describe(model) -> str:
    from ..models._base import parameter_names

    return ", ".join(f"{name}={float(getattr(model, name)):g}" for name in parameter_names(model))


def _distinct_orbits(model, ys, ps, max_period, mask, tol, same_tol, solver, steps, t0):
    """Minimal periods, one representative per orbit, multipliers at the minimal period."""
    if not len(ys):
        return []
    points = orbit_points(model, None, None, ys, max_period, solver, steps, t0)
    # Minimal period: the smallest divisor q of p with P^q(y) = y (mod 2 pi).
    back = _angle_distance(points, points[:, :1], mask) < same_tol  # (m, max_period)
    minimal = ps.copy()
    for q in range(max_period - 1, 0, -1):  # descending: the smallest q is written last
        minimal = np.where((ps % q == 0) & back[:, q], q, minimal)
    canonical = []  # (q, points (q, n)) of distinct orbits
    for q in np.unique(minimal):
        group = points[minimal == q, :q]  # (k, q, n)
        # Canonical point: the lexicographically smallest of the q (rounded, so that
        # Newton's last digits do not decide), so that results do not depend on which
        # seed found the orbit.
        keys = np.round(group, 6)
        start = np.array([min(range(q), key=lambda k: tuple(row[k])) for row in keys])
        group = np.stack([np.roll(g, -s, axis=0) for g, s in zip(group, start)])
        # Distinct orbits: a candidate is a duplicate when its point is within same_tol
        # of any point of an orbit already kept (robust even if the canonical choice
        # differed between two copies).
        kept = []
        for candidate in group:
            if kept:
                others = np.stack(kept)  # (kept, q, n)
                if np.min(_angle_distance(others, candidate[0], mask)) < same_tol:
                    continue
            kept.append(candidate)
        canonical.extend((int(q), orbit) for orbit in kept)
    states = np.stack([pts[0] for _, pts in canonical])
    periods = np.array([q for q, _ in canonical])
    # A few Newton steps at the minimal period: a q-orbit found as a fixed point of P^2q
    # is polished where its own residual is measured.
    size = bucket(len(canonical))
    refined, residuals, _, windings, jacs = (
        np.asarray(a)[: len(canonical)]
        for a in _refine(
            model,
            jnp.asarray(pad_rows(states, size)),
            jnp.asarray(pad_rows(periods, size)),
            jnp.asarray(tol),
            jnp.asarray(4),
            jnp.asarray(0.5),
            solver,
            steps,
            t0,
        )
    )
    angles = np.flatnonzero(mask)
    orbits = []
    for (q, pts), y, jac, winding, residual in zip(canonical, refined, jacs, windings, residuals):
        pts = pts.copy()
        pts[0] = y
        multipliers = np.linalg.eigvals(jac)
        multipliers = multipliers[np.argsort(-np.abs(multipliers), kind="stable")]
        orbits.append(
            PeriodicOrbit(
                period=int(q),
                winding=tuple(int(winding[i]) for i in angles),
                state=pts[0],
                points=pts,
                multipliers=multipliers,
                stable=bool(np.all(np.abs(multipliers) < 1.0)),
                residual=float(residual),
            )
        )
    orbits.sort(key=lambda o: (o.period, o.winding, tuple(o.state)))
    return orbits
