"""Why the cutting model is exactly scale-equivariant, on any IEEE-754 CPU.

The geometric-similarity test (``tests/dem/test_cutting_similarity.py``) scales a
specimen, cutter and travel by s = 2 and requires the force history to be exactly 2x the
original's, bit for bit. That holds on every x86-64 (or other IEEE-754) machine and
library build only because every floating-point operation that a length, force, mass
or time passes through in a run is one that commutes exactly with a power-of-2 scale:

- ``+ - * /`` and ``sqrt`` are correctly rounded by IEEE 754, so
  ``round(2a op 2b) = 2 round(a op b)`` (barring overflow and subnormals, which lengths of
  1e-6-1 m, forces and times in this model never reach). A fused multiply-add is
  correctly rounded too, so whether the compiler contracts ``a*b + c`` (it does not
  without fast-math) or the CPU has FMA does not matter; neither does SIMD width, since
  without fast-math the compiler may not reassociate, and both runs execute the same
  operations in the same order.
- comparisons and ``floor(x / cell)`` cell indices scale exactly;
- the run's transcendental functions (``cos``/``sin`` of the rake and ray angles,
  ``tan`` of the friction angle, ``exp``/``log`` of the damping ratio) take arguments that
  do not scale, so both runs get the same value whatever library computes it.

libm functions whose argument does scale are avoided in the run: ``hypot`` is not
required to be correctly rounded, glibc picks its implementation by CPU features at load
time and numpy may use its own SIMD kernels, so ``hypot(2x, 2y) == 2 hypot(x, y)`` is a
property of one machine, not of the arithmetic. The distances of the neighbour search,
the cleaning zone and the pressure surfaces are therefore ``sqrt(dx*dx + dy*dy)``. On
the machine that reported issue 20 the bit-for-bit test failed from sample 174 on (the
first contact); on the machine that fixed it (AMD EPYC, AVX2/FMA, glibc 2.36) hypot
happened to scale exactly, so the cause could not be reproduced there: the rule above
removes every operation that can differ. Reporting code (``Engine.contacts``, error
messages) may still use ``hypot``.

Any new code on the run's path must keep to these operations; a library call on a
scaled length (``np.hypot``, ``np.power`` with a fractional exponent, ``np.arctan2`` of
lengths) breaks the claim, and the test then fails at the first differing sample.
"""
