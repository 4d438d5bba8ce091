"""Registry of the specimens shipped for cutting runs, and how each was made.

Each entry names a file under ``dem/data`` and the `dem.genesis` settings and seed
that reproduce it bit for bit (``bench/make_specimens.py`` rebuilds them).
A specimen is a packing and its bonded pairs; the micro-parameters come from a
named material when the state is built (`dem.cutting.build.shipped_specimen`,
``[specimen] material``), by default the calibrated Ledgerwood material
(`dem.materials.calibrated_ledgerwood`): parallel-bond strengths and
the contact/bond moduli are stresses, and in 2D the contact stiffness
``k = t E_c`` does not depend on the radius, so the bonded-particle model's
macro-properties are, to first order, independent of particle size (Potyondy &
Cundall 2004, §3.1: scale invariance at a fixed radius ratio and resolution).
``bench/dem_cutting_study.py finesize`` checks it with a UCS test on an
all-fine specimen. That holds for the brittle bond only: a softening bond's
fracture energy G is a material constant while the brittle bond's energy at
peak scales with the radius, so the softening material
(`dem.materials.calibrated_ledgerwood_soft`) is stronger at the fine radii
(`dem.materials.calibrated_ledgerwood_soft_fine` is calibrated there).

``ledgerwood_seed0``
    The calibration's 25 mm x 50 mm seed-0 specimen, ``R_min`` 0.35 mm, ratio
    1.8 (1349 disks).
``ledgerwood_graded_seed0``
    25 mm x 10 mm, graded: the top 4 mm (the cutting zone) with radii three
    times finer (``R_min`` 0.117 mm, ratio 1.8), the coarse Ledgerwood body
    below, packed and bonded together in one vessel, so the interface is bonded
    like the bulk. A fixed-depth scratch of 0.5-2 mm is then 1.5-6 mean fine
    diameters (0.33 mm) deep instead of 0.5-2 coarse ones.

References
----------
Potyondy, D.O. and Cundall, P.A. (2004). A bonded-particle model for rock.
Int. J. Rock Mech. Min. Sci. 41, 1329-1364. https://doi.org/10.1016/j.ijrmms.2004.09.011
"""
from __future__ import annotations

import dataclasses
import math
from importlib import resources

from ..errors import DemError
from ..genesis import GenesisSettings, Specimen, make_specimen

__all__ = ["SPECIMENS", "load_specimen", "regenerate_specimen", "scaled_specimen",
           "specimen_settings"]

#: name -> shipped file (under ``dem/data``), genesis overrides and seed
SPECIMENS = {
    "ledgerwood_seed0": {
        "file": "ledgerwood_specimen_seed0.npz", "seed": 0, "settings": {},
        "description": "calibrated Ledgerwood, 25 mm x 50 mm, R_min 0.35 mm"},
    "ledgerwood_graded_seed0": {
        "file": "ledgerwood_graded_seed0.npz", "seed": 0,
        "settings": {"width_m": 25.0e-3, "height_m": 10.0e-3, "fine_layer_m": 4.0e-3,
                     "fine_factor": 3.0},
        "description": "graded Ledgerwood, 25 mm x 10 mm, top 4 mm with R_min 0.117 mm "
                       "over a R_min 0.35 mm body"},
}


def _entry(name):
    if name not in SPECIMENS:
        raise DemError(f"specimen name={name!r} is not a shipped specimen; choose one of "
                       f"{sorted(SPECIMENS)}")
    return SPECIMENS[name]


def specimen_settings(name) -> GenesisSettings:
    """The `GenesisSettings` of a registered specimen (Ledgerwood micro-geometry)."""
    return GenesisSettings(**_entry(name)["settings"])


def regenerate_specimen(name) -> Specimen:
    """Build a registered specimen again by genesis from its settings and seed."""
    e = _entry(name)
    return make_specimen(specimen_settings(name), seed=e["seed"])


def load_specimen(name="ledgerwood_seed0") -> Specimen:
    """The shipped specimen `name` (package data; its digest is checked on reading)."""
    e = _entry(name)
    ref = resources.files("dem").joinpath("data", e["file"])
    if not ref.is_file():
        raise DemError(f"{ref}: specimen {name!r} is not shipped; run bench/make_specimens.py")
    with ref.open("rb") as f:
        return Specimen.from_npz(f)


#: the `GenesisSettings` fields that are lengths (scaled by `scaled_specimen`)
_LENGTH_SETTINGS = ("width_m", "height_m", "r_min_m", "fine_layer_m")


def _scaled_lengths(obj, f):
    """Copy of an ``info`` mapping with every number (or list of numbers) under a key
    ending in ``_m`` multiplied by `f`, nested mappings included."""
    out = {}
    for k, v in obj.items():
        if isinstance(v, dict):
            out[k] = _scaled_lengths(v, f)
        elif k.endswith("_m") and isinstance(v, (int, float)) and not isinstance(v, bool):
            out[k] = float(v) * f
        elif k.endswith("_m") and isinstance(v, (list, tuple)) and all(
                isinstance(x, (int, float)) for x in v):
            out[k] = [float(x) * f for x in v]
        else:
            out[k] = v
    return out


def scaled_specimen(specimen: Specimen, factor) -> Specimen:
    """A geometrically similar specimen: every position, radius and vessel size
    multiplied by `factor` (the same packing and bonds, `factor` times coarser).

    Why it is useful: with the out-of-plane thickness kept, the 2D contact stiffness
    ``k = t E_c`` does not depend on the radius, masses scale as factor^2, forces as
    factor and the critical time step as factor. The brittle bond and the size-scaled
    softening bond (`dem.BondParams.softening_ratio`) are stress laws. So a
    fixed-depth cut of depth ``factor x d``, with the cutter, the block, the cleaning
    zone and the travel all scaled by `factor`, at the same speed and mud pressure, is
    the same run in scaled units: every force is ``factor`` times as large, the
    specific energy the same. At a power of 2 every floating-point operation scales
    exactly and the force history agrees bit for bit
    (``tests/dem/test_cutting_similarity.py``, with cleaning and mud pressure). At
    other factors it is the same run in exact arithmetic only: the round-off differs
    and the chaotic dynamics part ways, so the two runs agree at best statistically.
    Any length such a cut shows, such as the depth where a scratch leaves its ductile
    plateau, is therefore proportional to the particle size, with every other length
    scaled with it.

    Not covered, because each carries a scale of its own:

    - a fixed fracture energy G (`dem.BondParams.fracture_energy_J_m2`, a length
      G E / sigma^2; the test shows the similarity fails);
    - a fixed bond radius or length (`BondParams.radius_m`, `length_m`);
    - bond viscosities (N s/m, N m s/rad);
    - the tool models of force-controlled runs: W, the masses, the damper C and a
      `CurveSpring` table would have to scale as factor, factor^2, factor and
      (force, deflection) x factor.

    Rolling resistance (k_r = k_s R^2, cap mu_r R Fn) is dimensionally consistent, but
    it is not tested here.

    Parameters
    ----------
    specimen : dem.genesis.Specimen
        The specimen to scale.
    factor : float
        Length scale factor, > 0 and finite. [-]

    Returns
    -------
    dem.genesis.Specimen
        The scaled copy. Thickness, density, bonds and seed are unchanged. The lengths
        among the settings, and the ``info`` entries ending in ``_m`` (nested ones
        included), are scaled, and ``info["scaled_by"]`` is set. Genesis's own records,
        such as ``info["time_step_s"]``, are kept as they were.
    """
    if not isinstance(specimen, Specimen):
        raise DemError(f"scaled_specimen: specimen must be a dem.genesis.Specimen, got "
                       f"{type(specimen).__name__}")
    try:
        f = float(factor)
    except (TypeError, ValueError):
        raise DemError(f"scaled_specimen: factor={factor!r} is not a number") from None
    if not (math.isfinite(f) and f > 0):
        raise DemError(f"scaled_specimen: factor={factor!r} must be finite and > 0")
    settings = dict(specimen.settings)
    for k in _LENGTH_SETTINGS:
        if settings.get(k) is not None:
            settings[k] = float(settings[k]) * f
    info = _scaled_lengths(specimen.info, f)
    info["scaled_by"] = f * float(info.get("scaled_by", 1.0))
    return dataclasses.replace(specimen, positions_m=specimen.positions_m * f,
                               radii_m=specimen.radii_m * f, width_m=specimen.width_m * f,
                               height_m=specimen.height_m * f, settings=settings, info=info)
