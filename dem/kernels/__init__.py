"""Numba kernels of the DEM engine (structure-of-arrays, float64/int64).

``layout`` names the rows of the packed arrays, ``build`` holds the neighbour
and wall-candidate list builders, ``step`` the time-step loop and the
energy/contact read-outs. The hot kernels that call each other live in one
module (``step``) because Numba's on-disk cache only notices edits to the file
that defines a function.
"""
