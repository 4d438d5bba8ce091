"""The one place for the Numba JIT flags of the ``dem`` kernels.

``cache=True`` so a kernel compiles once per machine; ``fastmath=False`` so the
floating-point results do not depend on the compiler's re-association (the
reproducibility tests compare bit for bit); ``error_model="numpy"`` so a float
division is a plain IEEE division (no zero-division test and exception path in
every inner loop; the kernels guard their divisions themselves). Setting the environment variable
``NUMBA_DISABLE_JIT=1`` before import turns every kernel into plain Python
(`numba.prange` then is `range`), which the tests use for a pure-Python
reference on tiny cases.
"""
from __future__ import annotations

import functools
import os

# GNU OpenMP threads spin while they wait for work; on a machine shared by more
# runnable processes than cores this made a 2-thread step 10x slower than one
# thread (measured). Sleeping waits cost a few microseconds per parallel region
# instead. Set OMP_WAIT_POLICY=ACTIVE before importing dem to choose spinning.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba  # noqa: E402

__all__ = ["njit", "pnjit", "prange", "set_threads", "get_threads", "JIT_DISABLED"]

JIT_DISABLED = bool(numba.config.DISABLE_JIT)

#: serial kernels
njit = functools.partial(numba.njit, cache=True, fastmath=False, nogil=True,
                         error_model="numpy")
#: kernels with `prange` loops (threads come from `numba.set_num_threads`)
pnjit = functools.partial(numba.njit, cache=True, fastmath=False, nogil=True,
                          error_model="numpy", parallel=True)
prange = numba.prange


def set_threads(n: int) -> None:
    """Set the number of threads the parallel kernels use. [-]"""
    if not JIT_DISABLED:
        numba.set_num_threads(int(n))


def get_threads() -> int:
    """Number of threads the parallel kernels use now. [-]"""
    return 1 if JIT_DISABLED else int(numba.get_num_threads())
