"""The arrays a compiled entry point accepts, and the error naming the one it refused.

The kernels' eager signatures take C-contiguous float64 arrays of fixed shapes and never
compile another specialisation; numba's own refusal lists every argument's type. The
Python faces catch it (a ``try`` costs nothing while no exception is raised) and raise this
error instead, which names the argument, what was found and what was expected.
"""

from __future__ import annotations

import numpy as np


def _problem(value, shape: tuple[int, ...]) -> str | None:
    if not isinstance(value, np.ndarray):
        return f"a {type(value).__name__}"
    found = []
    if value.dtype != np.float64:
        found.append(f"dtype {value.dtype}")
    if value.shape != shape:
        found.append(f"shape {value.shape}")
    if not value.flags.c_contiguous:
        found.append("a non-contiguous layout")
    return ", ".join(found) or None


def refused_argument(where: str, named: dict[str, tuple[object, tuple[int, ...]]]) -> TypeError:
    """TypeError naming the first of ``named`` (name -> (value, expected shape)) that is not
    a C-contiguous float64 array of its shape; a generic one if all of them are."""
    for name, (value, shape) in named.items():
        problem = _problem(value, shape)
        if problem is not None:
            return TypeError(f"{where}: {name}: found {problem}, expected a C-contiguous "
                             f"float64 array of shape {shape} (np.ascontiguousarray(x, float))")
    return TypeError(f"{where}: the compiled kernel refused its arguments "
                     f"({', '.join(named)}), expected C-contiguous float64 arrays")
