"""Global JAX settings for the suite, as diffrax and equinox set them."""

import os

# Tests are written for one host CPU device unless they start a subprocess of their own.
os.environ.setdefault("JAX_PLATFORMS", "cpu")

import jax  # noqa: E402

import jaxpend  # noqa: E402, F401  (turns x64 on, as users get it)

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")
jax.config.update("jax_numpy_dtype_promotion", "strict")

# Property tests are checked for correctness, not speed: on a shared 2-core machine a
# deadline would only make them flaky.
from hypothesis import settings  # noqa: E402

settings.register_profile("jaxpend", deadline=None)
settings.load_profile("jaxpend")
