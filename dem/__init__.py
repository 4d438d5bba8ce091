"""dem: a Numba 2D bonded-particle DEM of rock cutting (imports no sibling package)."""
