"""NumPy values in JSON: the `default=` of every `json.dump` that writes results."""

import numpy as np

__all__ = ["to_builtin"]


def to_builtin(value):
    """A NumPy scalar as the Python number it holds, an array as nested lists.

    **Raises:** `TypeError` for anything else, as `json.dump` expects of its `default`.
    """
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
