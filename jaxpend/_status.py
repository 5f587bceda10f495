"""Per-member status codes: one failed member gets NaN and a code, never spoils a batch."""

STATUS_OK = 0
STATUS_NONFINITE = 1  # the state became NaN or infinite (diverged)
STATUS_MAX_STEPS = 2  # an adaptive solve ran out of steps (or the solver reported failure)

STATUS_NAMES = {STATUS_OK: "ok", STATUS_NONFINITE: "non-finite", STATUS_MAX_STEPS: "max_steps"}
