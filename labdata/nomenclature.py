"""The one place where bitrock's quantities, column names and units are defined.

Every table the suite writes names its unit in each column (``force_kN``,
``rop_m_per_h``); this module says, per quantity, its physical dimension and
the canonical unit the loaders convert to. Loaders accept any unit of the
right dimension (see `labdata.units`) and rename the column to the canonical
name given here.

``dem`` imports no sibling package, so it cannot import this module; its
output column names are checked against `ALL_COLUMNS` by the test suite.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "Quantity", "QUANTITIES", "canonical_column", "ACTUATOR_COLUMNS", "DRILLOFF_COLUMNS",
    "SIEVE_COLUMNS", "ACTUATOR_REQUIRED", "DRILLOFF_REQUIRED", "SIEVE_REQUIRED",
    "DRILLOFF_REQUIRED_DEPTH_INDEXED", "NONNEGATIVE",
    "ACTUATOR_META", "DRILLOFF_META", "SIEVE_META", "AE_SIDECAR", "ALL_COLUMNS", "KINDS",
    "PAN_APERTURE_UM", "ASTM_D6913_SIEVES_UM",
]

KINDS = ("actuator", "drilloff", "sieve", "ae")


@dataclass(frozen=True)
class Quantity:
    """A physical quantity: its dimension, canonical unit and meaning."""

    name: str
    dimension: str
    unit: str
    description: str

    @property
    def column(self) -> str:
        """Canonical column name ``<name>_<unit>`` (or the unit alone for ``rpm``)."""
        return self.name if self.name == self.unit else f"{self.name}_{self.unit}"


def _q(name, dimension, unit, description):
    return Quantity(name, dimension, unit, description)


QUANTITIES: dict[str, Quantity] = {q.name: q for q in [
    # time base
    _q("time", "time", "s", "time from the start of the record"),
    # actuator
    _q("displacement", "length", "mm", "actuator displacement"),
    _q("force", "force", "kN", "load-cell force"),
    _q("velocity", "velocity", "mm_s", "actuator velocity"),
    _q("amplitude", "length", "mm", "displacement amplitude"),
    _q("frequency", "frequency", "Hz", "drive frequency"),
    _q("preload", "force", "kN", "static mean force"),
    _q("sample_rate", "frequency", "Hz", "sampling rate"),
    _q("fixture_mass", "mass", "kg", "mass between load cell and specimen"),
    _q("channel_skew", "time", "s", "force sampled this long after displacement"),
    _q("stiffness", "stiffness", "kN_mm", "spring stiffness K"),
    _q("damping", "damping", "Ns_mm", "viscous damping coefficient C"),
    # drill-off
    _q("depth", "length", "mm", "bit depth"),
    _q("wob", "force", "kN", "weight on bit"),
    _q("rpm", "rotational_speed", "rpm", "rotary speed"),
    _q("rated_rpm", "rotational_speed", "rpm", "rated rotary speed"),
    _q("torque", "torque", "Nm", "torque on bit"),
    _q("vibration", "length", "mm", "axial vibration displacement (laser)"),
    _q("bhp", "pressure", "psi", "bottom-hole pressure"),
    _q("spp", "pressure", "psi", "standpipe pressure"),
    _q("flow", "flow_rate", "gpm", "flow rate (US gpm)"),
    _q("rop", "velocity", "m_per_h", "rate of penetration"),
    _q("bit_diameter", "length", "mm", "bit diameter"),
    _q("ucs", "pressure", "MPa", "rock unconfined compressive strength"),
    _q("mse", "pressure", "MPa", "mechanical specific energy"),
    _q("doc", "length", "mm", "depth of cut per revolution"),
    # field (MWD / surface) drilling logs
    _q("ecd", "density", "g_cm3", "equivalent circulating density"),
    _q("downhole_speed", "rotational_speed", "rpm", "downhole (collar) rotary speed, MWD"),
    _q("turbine_speed", "rotational_speed", "rpm", "MWD turbine speed (follows the flow)"),
    _q("stick_slip", "rotational_speed", "rpm",
       "stick-slip indicator: peak-to-peak downhole rotary speed"),
    _q("shock_risk", "index", "idx", "shock risk level (vendor index)"),
    _q("shock_level", "index", "idx", "shock level (vendor index)"),
    _q("shock_peak", "acceleration", "gn", "peak shock acceleration"),
    _q("gamma_ray", "gamma_ray", "gAPI", "natural gamma ray"),
    _q("annulus_temperature", "temperature", "C", "annulus temperature downhole"),
    _q("pump_rate", "frequency", "spm", "mud-pump stroke rate"),
    # sieve
    _q("aperture", "length", "um", "sieve aperture"),
    _q("retained", "mass", "g", "mass retained on the sieve"),
    _q("dry_mass", "mass", "g", "dry mass before sieving"),
    _q("passing", "fraction", "pct", "cumulative percent passing"),
    _q("size", "length", "um", "particle size"),
    # acoustic emission
    _q("gain", "level", "dB", "preamplifier gain"),
    _q("trigger", "voltage", "V", "trigger level"),
    _q("amplitude_v", "voltage", "V", "peak amplitude"),
    _q("energy", "energy", "J", "energy"),
    # extra channels the lab may carry
    _q("temperature", "temperature", "C", "temperature"),
    _q("pressure", "pressure", "MPa", "pressure"),
    _q("mass", "mass", "kg", "mass"),
    _q("length", "length", "mm", "length"),
    _q("voltage", "voltage", "V", "voltage"),
]}


def canonical_column(quantity: str) -> str:
    """Canonical column name of ``quantity`` (``"force"`` -> ``"force_kN"``)."""
    return QUANTITIES[quantity].column


# Canonical data columns per record kind (what loaders return).
ACTUATOR_COLUMNS = ("time_s", "displacement_mm", "force_kN", "velocity_mm_s")
ACTUATOR_REQUIRED = ("time_s", "displacement_mm", "force_kN")
DRILLOFF_COLUMNS = ("time_s", "depth_mm", "wob_kN", "rpm", "torque_Nm", "vibration_mm",
                    "bhp_psi", "flow_gpm", "rop_m_per_h", "spp_psi")
DRILLOFF_REQUIRED = ("time_s", "depth_mm", "wob_kN")
# A depth-indexed field log (LAS indexed by DEPT) has no clock: time is optional there.
DRILLOFF_REQUIRED_DEPTH_INDEXED = ("depth_mm", "wob_kN")
# Drilling-mechanics quantities that cannot be negative: a negative logged value is a
# sensor offset or an invalid sample (a field log's -24 kkgf WOB) and is masked.
NONNEGATIVE = frozenset({"wob", "torque", "rpm", "rop", "flow", "spp", "ecd"})
SIEVE_COLUMNS = ("aperture_um", "retained_g")
SIEVE_REQUIRED = SIEVE_COLUMNS

# Canonical metadata keys (lower case, unit in the key) and their quantities.
# Values of other units are converted to these keys (preload_lbf -> preload_kn).
ACTUATOR_META = {"element": None, "rings": None, "frequency_hz": "frequency",
                 "amplitude_mm": "amplitude", "preload_kn": "preload",
                 "sample_rate_hz": "sample_rate", "fixture_mass_kg": "fixture_mass",
                 "channel_skew_s": "channel_skew"}
DRILLOFF_META = {"bit_diameter_mm": "bit_diameter", "cutters": None, "compliance": None,
                 "rated_rpm": "rated_rpm", "ucs_mpa": "ucs", "run": None}
SIEVE_META = {"sample": None, "wob_kn": "wob", "compliance": None, "dry_mass_g": "dry_mass"}
AE_SIDECAR = ("gain_db", "trigger_v", "sensor", "pretrigger_samples", "record_start_ns")

# ASTM D6913 sieve stack used by the lab [um]; the pan is aperture 0, assigned 10 um.
ASTM_D6913_SIEVES_UM = (2000, 850, 630, 590, 420, 300, 160, 75, 37)
PAN_APERTURE_UM = 10.0

ALL_COLUMNS = frozenset(
    [q.column for q in QUANTITIES.values()]
    + list(ACTUATOR_COLUMNS) + list(DRILLOFF_COLUMNS) + list(SIEVE_COLUMNS))
