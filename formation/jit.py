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
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TextIO, TypeVar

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


_KERNELS: list[Callable] = []
"""Every function passed to `kernel`, in import order."""


def kernel(function: F) -> F:
    """`numba.njit(cache=True)(function)` when `ENABLED`, else `function` itself."""
    _KERNELS.append(function)
    if not ENABLED:
        return function
    return numba.njit(cache=True)(function)


def uncached() -> list[str]:
    """Imported kernels that have no compiled cache on disk yet (empty when not `ENABLED`).

    Looks for numba's index file `__pycache__/<module>.<name>-<line>.py<ver>.nbi` beside each
    kernel's source (numba's layout for `cache=True`). With `NUMBA_CACHE_DIR` set, numba caches
    elsewhere and every kernel looks uncached here (the announcement then always shows).
    """
    if not ENABLED:
        return []
    version = f"py{sys.version_info.major}{sys.version_info.minor}"
    missing = []
    for function in _KERNELS:
        source = Path(function.__code__.co_filename)
        index = source.parent / "__pycache__" / (
            f"{source.stem}.{function.__qualname__}-{function.__code__.co_firstlineno}.{version}.nbi")
        if not index.exists():
            missing.append(f"{function.__module__}.{function.__qualname__}")
    return missing


def announce_compilation(stream: TextIO | None = None) -> None:
    """Say so on `stream` (stdout: progress, not an error) when kernels will be compiled first,
    which takes a while once. Commands call it after their inputs are checked."""
    if uncached():
        print("compiling the simulation kernels with numba (once after an install or an upgrade; "
              "up to a minute, cached afterwards) ...", file=stream or sys.stdout, flush=True)


def interpreted(function: Callable) -> Callable:
    """The plain Python form of a kernel (its `py_func` when compiled)."""
    return getattr(function, "py_func", function)
