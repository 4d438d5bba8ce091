"""Report configuration: a TOML file read with `tomllib`, every key documented and checked.

A configuration file holds tables named after the report's parts; every key is optional
and defaults to the value below. An unknown table or key, or a value of the wrong type, is
an error naming the file, the table and the key (a typo must not be silently ignored: the
report would then not be the one asked for).

Keys (``[table] key = default`` -- meaning)::

    [report]
    title = "bitrock campaign report"   # heading of report.html
    sections = [...all...]              # sections to build, in the order of SECTION_KEYS
    max_table_rows = 200                # rows of a table shown in the HTML (CSV: all rows)
    float_format = "%.6g"               # printf format of every float in the CSV and HTML
    figure_formats = ["png", "svg"]     # files written to OUT/figures/ for each figure
    dpi = 100                           # resolution of the PNG figures [dots per inch]

    [damper]
    max_hysteresis_figures = 4          # records drawn as hysteresis loops (first N)
    max_surface_figures = 4             # fitted surfaces drawn (those with the most tests)
    force_law = "auto"                  # nonlinear force law fitted to the records flagged
                                        # nonlinear (damper.models: linear, bingham, dahl,
                                        # boucwen, auto = the simplest within the best's
                                        # margin); "": none
    max_force_law_fits = 12             # records (flagged nonlinear, first N) fitted

    [drilloff]
    confidence = 0.95                   # level of the ROP and MSE intervals [-]
    rated_rpm = 0.0                     # rated speed for normalised ROP; 0: from metadata [rpm]
    bit_diameter_mm = 0.0               # bit diameter for MSE; 0: from metadata [mm]
    mu = 0.0                            # Pessier-Fear friction without torque; 0: default [-]
    torque_location = ""                # "bit" or "surface"; "": from metadata
    max_log_figures = 3                 # logs drawn as depth/WOB vs time and spectra (first N)

    [cuttings]
    confidence = 0.95                   # level of the fitted-parameter intervals [-]

    [acoustic]
    enabled = true                      # run the AE pipeline (the slowest analysis)

    [validation]
    enabled = true                      # run the validation loop (reports.validation)
    max_figures = 3                     # loops drawn (those that found an effect first)

    [dem]
    predictions = ""                    # "": the cached DEM sweep shipped with bitrock
                                        # (dem/data/lab_sweep.csv); else a CSV (compliance,
                                        # wob_kN, rop_m_per_h[, rop_sd_m_per_h]) or the rows
                                        # of `bitrock dem sweep` (CSV, or its --json output:
                                        # tool or compliance, wob_N or bit_wob_kN,
                                        # doc_mean_m or rop_m_per_h[, seed ...]); relative
                                        # paths are relative to the configuration file
    cutters_sharing_wob = 2             # sweep tables: bit WOB = wob_N x this (lab bit: 2)
    cutters_per_track = 2               # DOC -> ROP: ROP = this x DOC x rpm x 60 (lab: 2)
    strength_scaling = true             # DEM DOC x UCS_DEM / UCS_lab (reports.sections.dem)
    dem_ucs_MPa = 0.0                   # UCS of the DEM rock; 0: the table's ucs_MPa, else
                                        # the shipped calibration's achieved mean [MPa]
"""
from __future__ import annotations

import copy
import tomllib
from pathlib import Path

from labdata.errors import InputError

__all__ = ["ConfigError", "DEFAULTS", "SECTION_KEYS", "load_config", "make_config"]

SECTION_KEYS = ("inventory", "damper", "drilloff", "cuttings", "acoustic", "dem", "validation",
                "provenance")

DEFAULTS = {
    "report": {"title": "bitrock campaign report", "sections": list(SECTION_KEYS),
               "max_table_rows": 200, "float_format": "%.6g",
               "figure_formats": ["png", "svg"], "dpi": 100},
    "damper": {"max_hysteresis_figures": 4, "max_surface_figures": 4, "force_law": "auto",
               "max_force_law_fits": 12},
    "drilloff": {"confidence": 0.95, "rated_rpm": 0.0, "bit_diameter_mm": 0.0, "mu": 0.0,
                 "torque_location": "", "max_log_figures": 3},
    "cuttings": {"confidence": 0.95},
    "acoustic": {"enabled": True},
    "validation": {"enabled": True, "max_figures": 3},
    "dem": {"predictions": "", "cutters_sharing_wob": 2, "cutters_per_track": 2,
            "strength_scaling": True, "dem_ucs_MPa": 0.0},
}

_FIGURE_FORMATS = ("png", "svg")


class ConfigError(InputError):
    """A report configuration that cannot be used (names the file, table and key)."""


def _type_ok(default, value) -> bool:
    if isinstance(default, bool):
        return isinstance(value, bool)
    if isinstance(default, float):
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if isinstance(default, int):
        return isinstance(value, int) and not isinstance(value, bool)
    if isinstance(default, list):
        return isinstance(value, list) and all(isinstance(v, str) for v in value)
    return isinstance(value, type(default))


def _type_name(default) -> str:
    if isinstance(default, bool):
        return "true or false"
    if isinstance(default, float):
        return "a number"
    if isinstance(default, int):
        return "an integer"
    if isinstance(default, list):
        return "a list of strings"
    return "a string"


def make_config(overrides=None, where="config") -> dict:
    """The defaults updated with ``overrides`` (a nested dict as read from TOML), checked.

    Parameters
    ----------
    overrides : dict, optional
        ``{table: {key: value}}``.
    where : str
        Name of the origin used in error messages (the file path).

    Raises
    ------
    ConfigError
        Unknown table or key, wrong type or a value out of range.
    """
    cfg = copy.deepcopy(DEFAULTS)
    for table, values in (overrides or {}).items():
        if table not in DEFAULTS:
            raise ConfigError(f"{where}: unknown table [{table}] (known: "
                              f"{', '.join(DEFAULTS)})")
        if not isinstance(values, dict):
            raise ConfigError(f"{where}: [{table}] must be a table of keys, got "
                              f"{type(values).__name__}")
        for key, value in values.items():
            if key not in DEFAULTS[table]:
                raise ConfigError(f"{where}: unknown key {key!r} in [{table}] (known: "
                                  f"{', '.join(DEFAULTS[table])})")
            default = DEFAULTS[table][key]
            if not _type_ok(default, value):
                raise ConfigError(f"{where}: [{table}] {key} must be {_type_name(default)}, "
                                  f"got {value!r}")
            cfg[table][key] = float(value) if isinstance(default, float) else value
    _check_values(cfg, where)
    return cfg


def _check_values(cfg, where):
    rep = cfg["report"]
    bad = [s for s in rep["sections"] if s not in SECTION_KEYS]
    if bad:
        raise ConfigError(f"{where}: [report] sections: unknown section(s) "
                          f"{', '.join(map(repr, bad))} (known: {', '.join(SECTION_KEYS)})")
    bad = [f for f in rep["figure_formats"] if f not in _FIGURE_FORMATS]
    if bad or not rep["figure_formats"]:
        raise ConfigError(f"{where}: [report] figure_formats must be some of "
                          f"{', '.join(_FIGURE_FORMATS)}, got {rep['figure_formats']!r}")
    if "png" not in rep["figure_formats"]:
        # the HTML embeds the PNG rendering; without it the report would have no figures
        raise ConfigError(f"{where}: [report] figure_formats must include 'png' (the HTML "
                          "report embeds the PNG figures)")
    try:
        rep["float_format"] % 1.5
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: [report] float_format {rep['float_format']!r} is not a "
                          "printf format for one number (e.g. '%.6g')") from None
    for table, key, lo in (("report", "max_table_rows", 1), ("report", "dpi", 10),
                           ("damper", "max_hysteresis_figures", 0),
                           ("damper", "max_surface_figures", 0),
                           ("damper", "max_force_law_fits", 0),
                           ("validation", "max_figures", 0),
                           ("dem", "cutters_sharing_wob", 1),
                           ("dem", "cutters_per_track", 1), ("dem", "dem_ucs_MPa", 0),
                           ("drilloff", "max_log_figures", 0)):
        if cfg[table][key] < lo:
            raise ConfigError(f"{where}: [{table}] {key} must be >= {lo}, got "
                              f"{cfg[table][key]!r}")
    for key in ("confidence",):
        for table in ("drilloff", "cuttings"):
            if not 0.5 <= cfg[table][key] < 1.0:
                raise ConfigError(f"{where}: [{table}] {key} must be in [0.5, 1), got "
                                  f"{cfg[table][key]!r}")
    for key in ("rated_rpm", "bit_diameter_mm", "mu"):
        if cfg["drilloff"][key] < 0:
            raise ConfigError(f"{where}: [drilloff] {key} must be >= 0 (0: from the "
                              f"metadata), got {cfg['drilloff'][key]!r}")
    laws = ("", "auto", "linear", "bingham", "dahl", "boucwen")
    if cfg["damper"]["force_law"] not in laws:
        raise ConfigError(f"{where}: [damper] force_law must be one of "
                          f"{', '.join(map(repr, laws))}, got {cfg['damper']['force_law']!r}")
    if cfg["drilloff"]["torque_location"] not in ("", "bit", "surface"):
        raise ConfigError(f"{where}: [drilloff] torque_location must be 'bit', 'surface' or "
                          f"'' (from the metadata), got {cfg['drilloff']['torque_location']!r}")


def load_config(path=None) -> dict:
    """Read and check a TOML report configuration; ``None`` gives the defaults.

    Relative paths in the file (``[dem] predictions``) are resolved against the file's
    folder.

    Raises
    ------
    ConfigError
        Not valid TOML (with the line), or a bad table, key or value.
    FileNotFoundError
        No such file.
    """
    if path is None:
        return make_config()
    p = Path(path)
    try:
        with open(p, "rb") as fh:
            raw = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from None
    cfg = make_config(raw, where=str(p))
    pred = cfg["dem"]["predictions"]
    if pred and not Path(pred).is_absolute():
        cfg["dem"]["predictions"] = str((p.parent / pred).resolve())
    return cfg
