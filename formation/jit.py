"""Compile the hot loops with numba when it is installed: one source, compiled or interpreted.

The per-step work of the formation scenario is tiny arrays (5 robots, 8 sensors, 4 learners):
numpy pays ~1–3 µs of call overhead per operation and the step is hundreds of them. The kernels
(`formation.sensors.kernels`, `formation.learners.kernels`) are plain Python loops over numpy
arrays and floats, written in the subset numba compiles. `kernel(f)` compiles `f` with
`numba.njit(cache=True)` when numba is importable and `FORMATION_JIT` is not `0`; otherwise `f`
runs as ordinary (slow but identical) Python. Each compiled kernel keeps the interpreted one as
`f.py_func`; the tests run both on the same inputs.

Compiled code is cached in `__pycache__` beside the source, so only the first process after an
install or an edit pays the compile time (a few seconds).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import TypeVar

F = TypeVar("F", bound=Callable)

ENABLED = False
"""True when the kernels are compiled (numba importable and `FORMATION_JIT` is not `0`)."""

if os.environ.get("FORMATION_JIT", "1") != "0":
    try:
        import numba
    except ImportError:  # the kernels run as plain Python
        numba = None
    else:
        ENABLED = True


def kernel(function: F) -> F:
    """`numba.njit(cache=True)(function)` when `ENABLED`, else `function` itself."""
    if not ENABLED:
        return function
    return numba.njit(cache=True)(function)


def interpreted(function: Callable) -> Callable:
    """The plain Python form of a kernel (its `py_func` when compiled)."""
    return getattr(function, "py_func", function)
