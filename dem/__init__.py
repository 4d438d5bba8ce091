"""dem: a Numba 2D bonded-particle DEM of rock cutting (imports no sibling package).

See `dem.engine` for the API summary. Main names: `State`, `Walls`, `Simulation`,
`ContactParams`, `BondParams`, `DampingParams`, `add_bonds`, `bond_touching`,
`critical_timestep`, `DemError`.
"""
from .bonds import add_bonds, bond_geometry, bond_touching
from .energy import EnergyBalance
from .engine import Simulation
from .errors import DemError
from .integrate import critical_timestep
from .neighbors import brute_force_pairs, touching_pairs, verlet_pairs
from .params import (BondParams, ContactParams, DampingParams, damping_ratio_to_restitution,
                     restitution_to_damping_ratio)
from .state import (FIX_ALL, FIX_ROT, FIX_X, FIX_Y, MODE_INTACT, MODE_SHEAR, MODE_TENSION,
                    Bonds, State)
from .walls import Walls

__all__ = ["State", "Bonds", "Walls", "Simulation", "ContactParams", "BondParams",
           "DampingParams", "EnergyBalance", "DemError", "add_bonds", "bond_touching",
           "bond_geometry", "critical_timestep", "verlet_pairs", "brute_force_pairs",
           "touching_pairs", "restitution_to_damping_ratio", "damping_ratio_to_restitution",
           "FIX_X", "FIX_Y", "FIX_ROT", "FIX_ALL", "MODE_INTACT", "MODE_TENSION", "MODE_SHEAR"]
