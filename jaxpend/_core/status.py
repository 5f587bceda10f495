"""Per-member status codes: one failed member gets NaN and a code, never spoils a batch."""

STATUS_OK = 0
STATUS_NONFINITE = 1  # the state became NaN or infinite (diverged)
STATUS_MAX_STEPS = 2  # an adaptive solve ran out of steps (or the solver reported failure)

STATUS_NAMES = {STATUS_OK: "ok", STATUS_NONFINITE: "non-finite", STATUS_MAX_STEPS: "max_steps"}

# The status variable's attributes in a result's Dataset (CF's flag convention).
STATUS_ATTRS = {
    "long_name": "member status",
    "flag_values": sorted(STATUS_NAMES),
    "flag_meanings": " ".join(STATUS_NAMES[k].replace("-", "_") for k in sorted(STATUS_NAMES)),
}


def status_of(finite, failed=None):
    """The status per member: non-finite where not `finite`, max_steps where `failed`."""
    import jax.numpy as jnp

    status = jnp.where(finite, STATUS_OK, STATUS_NONFINITE)
    if failed is not None:
        status = jnp.where(failed, STATUS_MAX_STEPS, status)
    return status.astype(jnp.int32)


def mask_failed(outputs: dict, status) -> dict:
    """Failed members' outputs replaced: NaN for floats, 0 for integers, False for flags.

    `outputs` maps names to arrays whose leading axes are the batch (`status`'s shape).
    """
    import jax.numpy as jnp

    ok = status == STATUS_OK
    masked = {}
    for name, value in outputs.items():
        keep = ok.reshape(ok.shape + (1,) * (value.ndim - ok.ndim))
        if jnp.issubdtype(value.dtype, jnp.floating):
            fill = jnp.nan
        elif value.dtype == jnp.bool_:
            fill = False
        else:
            fill = 0
        masked[name] = jnp.where(keep, value, jnp.asarray(fill, value.dtype))
    return masked
