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

# How GNU OpenMP threads wait between the step's two parallel regions (measured on
# the 5k benchmark and an empty-region loop, 2 cores): sleeping at once
# (OMP_WAIT_POLICY=PASSIVE) costs about 60 us per region to wake the other thread,
# more than half a step, so two threads ran slower than one; spinning without end
# (ACTIVE, or libgomp's default of 300000 spins) is fastest on an idle machine but
# made a 2-thread step up to 10x slower than one thread on a machine shared by more
# runnable processes than cores. A bounded spin (GOMP_SPINCOUNT spins, a few
# milliseconds at most, then sleep) keeps the idle speed and bounds the loss under
# load. Set OMP_WAIT_POLICY or GOMP_SPINCOUNT before importing dem to choose otherwise.
if "OMP_WAIT_POLICY" not in os.environ:
    os.environ.setdefault("GOMP_SPINCOUNT", "300000")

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
