"""The batch through diffrax's `diffeqsolve`: adaptive steps, implicit solvers, and
members with their own step sizes. `simulate` imports this only on those paths."""

import math

import diffrax
import jax
import jax.numpy as jnp

from .lanes import FEWEST_MEMBERS, pad_members, unpadded

__all__ = ["solve_batch", "solve_each"]


def solve_batch(model, y0, t0, t1, dt0, save_ts, solver, controller, max_steps):
    """diffrax's own loop, without raising: (ys, num_steps, failed)."""
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(model),
        solver,
        t0,
        t1,
        dt0,
        y0,
        saveat=diffrax.SaveAt(ts=save_ts),
        stepsize_controller=controller,
        max_steps=max_steps,
        throw=False,
    )
    return sol.ys, sol.stats["num_steps"], sol.result != diffrax.RESULTS.successful


def solve_each(model, y0, t0, t1, dt0, save_ts, solver, controller, max_steps, shape):
    """vmap over the flattened batch: every member its own (adaptive) step sizes. A lone
    member runs with a copy of itself (`lanes.py`): alone it compiles to other code,
    which rounds otherwise."""
    size = math.prod(shape)
    padded = max(size, FEWEST_MEMBERS)

    def flat(leaf):
        return pad_members(jnp.broadcast_to(leaf, shape).reshape(size), padded)

    flat_model = jax.tree_util.tree_map(flat, model)
    flat_y0 = pad_members(y0.reshape(y0.shape[0], size), padded)
    flat_dt0 = flat(dt0)

    def one(member, y0_member, dt0_member):
        return solve_batch(
            member, y0_member, t0, t1, dt0_member, save_ts, solver, controller, max_steps
        )

    ys, steps, failed = jax.vmap(one, in_axes=(0, 1, 0), out_axes=(2, 0, 0))(
        flat_model, flat_y0, flat_dt0
    )
    return unpadded(ys, shape), unpadded(steps, shape), unpadded(failed, shape)
