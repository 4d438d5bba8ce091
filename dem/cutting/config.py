"""TOML configurations of cutting runs and sweeps, with the unit in every key.

`parse_run_config(text, source)` reads a run (the CLI reads the file; `dem`
never opens files itself); unknown tables or keys are errors naming the key
and the source, so a typo never silently falls back to a default. Keys and
their units::

    [specimen]  layer_mm (top layer of the shipped 25 x 50 mm calibrated
                Ledgerwood specimen, seed 0), cutter_width_mm (out-of-plane
                width Z = the state's thickness)
    [cutter]    length_mm, back_rake_deg, friction, second ("down" | "up")
    [run]       speed_m_s, distance_mm, depth_mm (fixed depth; omit with a
                [tool]), pressure_MPa or pressure_psi, chunk_steps,
                sample_steps, safety, seed
    [tool]      kind ("rigid" | "pvard"), wob_kN (bit WOB, shared by the
                layout's cutters), layout ("lab" | "field"), mass_kg,
                cutter_mass_kg, stiffness_kN_per_mm, damping_N_s_per_m
    [cleaning]  level (1-3; 0 switches cleaning off), zone_mm, every_steps
    [output]    rpm

The default speed is 1 m/s: on the shipped specimen the intrinsic specific
energy at 1 mm depth is 8.7, 8.3, 16.5, 25 and 56 MPa at 0.5, 1, 2, 4 and 8 m/s
(bench/dem_cutting_study.py), so faster cuts are inertia-dominated.

A sweep file has a ``[sweep]`` table (``wob_kN``, ``pressure_psi`` lists,
``tools`` list of "rigid"/"pvard", ``seeds``) over a ``[base]`` run.
"""
from __future__ import annotations

import copy
import tomllib

from ..errors import DemError

__all__ = ["RUN_KEYS", "DEFAULT_RUN", "parse_run_config", "parse_sweep_config", "PSI_PA"]

#: 1 psi in Pa
PSI_PA = 6894.757293168361

DEFAULT_RUN = {
    "specimen": {"layer_mm": 10.0, "cutter_width_mm": 13.0},
    "cutter": {"length_mm": 3.0, "back_rake_deg": 20.0, "friction": 0.5, "second": "down"},
    "run": {"speed_m_s": 1.0, "distance_mm": 15.0, "depth_mm": None, "pressure_MPa": 0.0,
            "chunk_steps": 5, "sample_steps": 50, "safety": 0.8, "seed": 0},
    "tool": None,
    "cleaning": {"level": 1, "zone_mm": 6.0, "every_steps": 500},
    "output": {"rpm": 60.0},
}
DEFAULT_TOOL = {"kind": "pvard", "wob_kN": 10.0, "layout": "lab", "mass_kg": None,
                "cutter_mass_kg": 0.5, "stiffness_kN_per_mm": 2.0, "damping_N_s_per_m": 2.0e3}

RUN_KEYS = {t: set(v) for t, v in DEFAULT_RUN.items() if isinstance(v, dict)}
RUN_KEYS["run"].add("pressure_psi")
RUN_KEYS["tool"] = set(DEFAULT_TOOL)
_TYPES = {"second": str, "kind": str, "layout": str}
_INTS = {"chunk_steps", "sample_steps", "seed", "level", "every_steps"}


def _loads(text, source):
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise DemError(f"{source}: not valid TOML: {e}") from None


def _merge_run(d, source, where=""):
    out = copy.deepcopy(DEFAULT_RUN)
    for table, vals in d.items():
        if table not in RUN_KEYS:
            raise DemError(f"{source}: unknown table [{where}{table}]; allowed: "
                           f"{sorted(RUN_KEYS)}")
        if not isinstance(vals, dict):
            raise DemError(f"{source}: [{where}{table}] must be a table")
        if table == "tool":
            out["tool"] = dict(DEFAULT_TOOL)
        for k, v in vals.items():
            if k not in RUN_KEYS[table]:
                raise DemError(f"{source}: [{where}{table}] unknown key {k!r}; allowed (units "
                               f"in the names): {sorted(RUN_KEYS[table])}")
            want = _TYPES.get(k)
            if want is str:
                if not isinstance(v, str):
                    raise DemError(f"{source}: [{where}{table}] {k} must be a string, got {v!r}")
            elif k in _INTS:
                if isinstance(v, bool) or not isinstance(v, int):
                    raise DemError(f"{source}: [{where}{table}] {k} must be an integer, got {v!r}")
            elif isinstance(v, bool) or not isinstance(v, (int, float)):
                raise DemError(f"{source}: [{where}{table}] {k} must be a number, got {v!r}")
            out[table][k] = v
    r = out["run"]
    if "pressure_psi" in r:
        if "pressure_MPa" in d.get("run", {}):
            raise DemError(f"{source}: [{where}run] give pressure_MPa or pressure_psi, not both")
        r["pressure_MPa"] = r.pop("pressure_psi") * PSI_PA / 1e6
    if out["tool"] is None and r["depth_mm"] is None:
        raise DemError(f"{source}: [{where}run] depth_mm is required without a [tool] table")
    if out["tool"] is not None and r["depth_mm"] is not None:
        raise DemError(f"{source}: [{where}run] depth_mm and [tool] exclude each other "
                       "(fixed-depth or force-controlled)")
    return out


def parse_run_config(text, source="<toml>") -> dict:
    """A run configuration: the defaults updated by the TOML text.

    Parameters
    ----------
    text : str
        TOML text.
    source : str
        Name used in error messages (the file path).

    Returns
    -------
    dict
        Tables ``specimen, cutter, run, tool (or None), cleaning, output``.
    """
    return _merge_run(_loads(text, source), source)


def parse_sweep_config(text, source="<toml>") -> dict:
    """A sweep: ``{"base": run dict, "wob_kN": [...], "pressure_psi": [...],
    "tools": [...], "seeds": [...]}``; the field matrix by default
    (DOMAIN.md section 6: 6 WOB x 5 BHP x 2 tools)."""
    d = _loads(text, source)
    unknown = set(d) - {"sweep", "base"}
    if unknown:
        raise DemError(f"{source}: unknown tables {sorted(unknown)}; a sweep has [sweep] "
                       "and [base]")
    sw = {"wob_kN": [40.0, 60.0, 80.0, 100.0, 120.0, 140.0],
          "pressure_psi": [0.0, 100.0, 200.0, 500.0, 1000.0], "tools": ["rigid", "pvard"],
          "seeds": [0]}
    for k, v in d.get("sweep", {}).items():
        if k not in sw:
            raise DemError(f"{source}: [sweep] unknown key {k!r}; allowed: {sorted(sw)}")
        if not isinstance(v, list) or not v:
            raise DemError(f"{source}: [sweep] {k} must be a non-empty list")
        sw[k] = v
    bad = [t for t in sw["tools"] if t not in ("rigid", "pvard")]
    if bad:
        raise DemError(f"{source}: [sweep] tools: {bad} not in ['pvard', 'rigid']")
    base = d.get("base", {})
    base.setdefault("tool", {})
    sw["base"] = _merge_run(base, source, where="base.")
    return sw
