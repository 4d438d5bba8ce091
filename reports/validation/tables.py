"""Drill-off campaigns -> one table of steps with everything recorded about them.

`campaign_step_table` analyses every drill-off log of a campaign with
`labdata.analysis.analyse_drilloff` and adds, per step, what the loop needs
beyond the analysis's columns: the log's metadata (``ucs_mpa, cutters,
rated_rpm``... and any extra key), the mean over the step's fit window of
every extra numeric channel (``bhp_psi, flow_gpm, spp_psi`` and whatever else
the file carried), the run order and the cumulative depth drilled before the
step (the bit's wear state).
"""
from __future__ import annotations

import re

import numpy as np
import pandas as pd

from labdata.analysis import analyse_drilloff
from labdata.errors import InputError

__all__ = ["campaign_step_table", "wob_windows", "natural_key", "normalise_units", "unit_factor",
           "LOOP_UNITS", "complete_rom_columns", "is_drilloff_table"]

_ANALYSED_CHANNELS = {"time_s", "depth_mm", "wob_kN", "rpm", "torque_Nm", "vibration_mm",
                      "rop_m_per_h"}


def natural_key(s):
    """Sort key that orders ``run-2`` before ``run-10``."""
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", str(s))]


def wob_windows(log, fraction=0.5, trim_fraction=0.15):
    """Fit window of a one-step log: where WOB exceeds a fraction of its top level.

    A fast alternative to change-point detection for the lab's one-step runs.

    Parameters
    ----------
    log : DrillOffLog
        The record.
    fraction : float
        On-bottom threshold as a fraction of the 99th-percentile WOB. [-]
    trim_fraction : float
        Fraction dropped at both ends of the on-bottom span (transients). [-]

    Returns
    -------
    list of (float, float)
        One ``(t_start_s, t_end_s)`` window. [s]
    """
    t = log.data["time_s"].to_numpy(float)
    w = log.data["wob_kN"].to_numpy(float)
    on = np.flatnonzero(w > fraction * np.nanpercentile(w, 99))
    if on.size < 10:
        raise InputError(f"{log.source}: channel 'wob_kN' has no on-bottom part above "
                         f"{fraction:.0%} of its top level")
    a, b = t[on[0]], t[on[-1]]
    return [(a + trim_fraction * (b - a), b - trim_fraction * (b - a))]


def campaign_step_table(records, windows="detect", order=None, **analyse_kwargs):
    """Analyse drill-off logs and join their steps into one table.

    Parameters
    ----------
    records : list of DrillOffLog
        The campaign's drill-off logs (other kinds are skipped).
    windows : {"detect", "wob"}
        Step windows: change-point detection (any log), or the fast WOB-threshold
        window of `wob_windows` (one-step logs only).
    order : list of str, optional
        Run names in drilling order; default ``meta["order"]`` when every log has
        it, else the natural order of the run names.
    **analyse_kwargs
        Passed to `labdata.analysis.analyse_drilloff`.

    Returns
    -------
    pandas.DataFrame
        The analysis's step columns plus metadata, mean extra channels,
        ``run_order`` and ``cum_depth_m`` [m] (depth drilled before the step).

    Raises
    ------
    InputError
        No drill-off log, a run named twice in ``order``, or a log without a run.
    """
    logs = [r for r in records if getattr(r, "kind", "drilloff") == "drilloff"
            and hasattr(r, "data")]
    if not logs:
        raise InputError("campaign_step_table: no drill-off log among the records")
    if windows not in ("detect", "wob"):
        raise InputError(f"windows: expected 'detect' or 'wob', got {windows!r}")
    names = [str(r.meta.get("run", r.source)) for r in logs]
    if order is None:
        if all("order" in r.meta for r in logs):
            order = [n for _, n in sorted(zip([float(r.meta["order"]) for r in logs], names))]
        else:
            order = sorted(names, key=natural_key)
    rank = {}
    for i, n in enumerate(order):
        if n in rank:
            raise InputError(f"order: run {n!r} is listed twice")
        rank[n] = i + 1
    frames = []
    for rec, name in zip(logs, names):
        if name not in rank:
            raise InputError(f"order: run {name!r} of {rec.source} is not in the given order")
        kw = dict(analyse_kwargs)
        if windows == "wob":
            kw["steps"] = wob_windows(rec)
        res = analyse_drilloff(rec, **kw)
        st = res.steps.copy()
        st["run"] = name
        df = rec.data
        t = df["time_s"].to_numpy(float)
        for col in df.columns:
            if col in _ANALYSED_CHANNELS or col in st.columns:
                continue
            if not pd.api.types.is_numeric_dtype(df[col]):
                continue
            v = df[col].to_numpy(float)
            means = []
            for a, b in zip(st["fit_start_s"], st["fit_end_s"]):
                sel = (t >= a) & (t <= b) & np.isfinite(v)
                means.append(float(np.median(v[sel])) if sel.any() else np.nan)
            st[col] = means
        for k, v in rec.meta.items():
            if k in st.columns or k in ("run",):
                continue
            if isinstance(v, bool):  # a yes/no key is a categorical candidate
                st[k] = str(v)
            elif isinstance(v, (int, float, str)):
                st[k] = v
        st["run_order"] = rank[name]
        # depth drilled in each step: its ROP x duration, scaled so that the run's steps add
        # up to the depth range the LVDT saw (the fit windows are trimmed, the bit is not)
        z = df["depth_mm"].to_numpy(float)
        z = z[np.isfinite(z)]
        total_m = float(np.percentile(z, 99.5) - np.percentile(z, 0.5)) * 1e-3
        share = st["rop_m_per_h"].to_numpy(float) * \
            (st["t_end_s"] - st["t_start_s"]).to_numpy(float)
        st["drilled_m"] = total_m * share / share.sum() if share.sum() > 0 else 0.0
        frames.append(st)
    table = pd.concat(frames, ignore_index=True)
    table = table.sort_values(["run_order", "step"], kind="stable").reset_index(drop=True)
    drilled = table["drilled_m"].to_numpy(float)
    table["cum_depth_m"] = np.concatenate([[0.0], np.cumsum(drilled)[:-1]])
    return table



# the loop's unit per dimension for a column in field units whose quantity is not in the
# nomenclature (``cutter_diameter_in`` -> ``cutter_diameter_mm``)
LOOP_UNITS = {"length": "mm", "force": "kN", "pressure": "MPa", "velocity": "m_per_h",
              "torque": "Nm", "mass": "kg", "temperature": "C", "stiffness": "N_m",
              "damping": "Ns_m", "flow_rate": "gpm"}
# words of `labdata.units.Unit.name` that mark a US field (non-metric) unit
_FIELD_WORDS = ("pound", "inch", "foot", "feet", "gallon", "fahrenheit", "kip", "-force",
                "barrel")


def _is_field_unit(u):
    name = u.name.lower()
    return any(w in name for w in _FIELD_WORDS)


def _unit_plan(name):
    """(Unit as read, loop Unit, loop column name) of a column, or None (no unit).

    A quantity of the nomenclature (`labdata.io.naming.parse_name`) goes to its
    canonical column; another ``<name>_<unit>`` in a field unit to `LOOP_UNITS`; a
    metric column of an unknown quantity is kept as read."""
    from labdata.errors import UnitError
    from labdata.io.naming import parse_name
    from labdata.units import UNITS, get_unit, split_name
    try:
        q, u = parse_name(name)
    except UnitError:
        return None
    if q is not None:  # a column already in the canonical unit keeps its name (ucs_mpa)
        to = get_unit(q.unit)
        return u, to, name if to.symbol == u.symbol else q.column
    stem, sym = split_name(name)
    if sym is None or sym not in UNITS:
        return None
    u = UNITS[sym]
    to = LOOP_UNITS.get(u.dimension)
    if to is None or not _is_field_unit(u):
        return u, u, name
    return u, get_unit(to), f"{stem}_{to}"


def normalise_units(table, where="table"):
    """Convert every column with a unit suffix to the loop's units, before any model sees it.

    A column of a quantity the nomenclature knows (`labdata.nomenclature.QUANTITIES`:
    ``wob_lbf``, ``rop_ft_per_h``, ``bit_diameter_in``, ``bhp_bar``) gets its canonical
    name and unit (``wob_kN``, ``rop_m_per_h``, ``bit_diameter_mm``, ``bhp_psi``); any
    other ``<name>_<unit>`` column in a US field unit (``cutter_diameter_in``) is
    converted to the unit of `LOOP_UNITS` for its dimension; a metric column of an
    unknown quantity is kept as read. Conversions are `labdata.units.convert`. A column
    whose loop name is already taken (``wob_kgf`` beside ``wob_kN``) is kept as read
    and the report says so.

    Parameters
    ----------
    table : pandas.DataFrame
        Rows as read (any units).
    where : str
        The file, for messages.

    Returns
    -------
    (pandas.DataFrame, list of dict)
        The converted table and, per converted (or kept) column, ``original, column, unit_from,
        unit_to, factor`` (loop value = factor x value as read; None for an offset unit
        such as F) and ``note``.

    Raises
    ------
    FormatError
        A unit column with a non-numeric value (the message names the file, column, row).
    """
    from labdata.errors import FormatError
    from labdata.units import convert
    names = [str(c) for c in table.columns]
    plans = [_unit_plan(n) for n in names]
    taken = {n for n, p in zip(names, plans) if p is None or p[2] == n}
    out, report = {}, []
    for name, col, plan in zip(names, table.columns, plans):
        if plan is None:
            out[name] = table[col]
            continue
        u, to, target = plan
        info = {"original": name, "column": name, "unit_from": u.symbol, "unit_to": u.symbol,
                "factor": 1.0, "note": ""}
        if target == name:
            out[name] = table[col]
            continue
        if target in taken:
            out[name] = table[col]
            info["note"] = f"kept as read: {target!r} is already in the table"
        else:
            vals = pd.to_numeric(table[col], errors="coerce")
            bad = (vals.isna() & table[col].notna()).to_numpy()
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                raise FormatError(where, f"column {name!r} (unit {u.symbol}) has the "
                                  f"non-numeric value {table[col].iloc[i]!r} in row {i + 1}")
            out[target] = convert(vals.to_numpy(float), u.symbol, to.symbol, u.dimension)
            f0 = convert(0.0, u.symbol, to.symbol, u.dimension)
            info.update(column=target, unit_to=to.symbol,
                        factor=None if f0 != 0 else float(convert(1.0, u.symbol, to.symbol,
                                                                  u.dimension)))
            taken.add(target)
        report.append(info)
    return pd.DataFrame(out, index=table.index), report


def unit_factor(report, column):
    """(name as read, unit as read, factor loop/as read) of a loop column, from
    `normalise_units`' report; the column itself and factor 1 when it was not converted."""
    for r in report:
        if r["column"] == column:
            return r["original"], r["unit_from"], r["factor"]
    from labdata.units import split_name
    return column, split_name(column)[1], 1.0


def is_drilloff_table(table) -> bool:
    """Whether a table (in the loop's units) holds drill-off steps: a weight on bit and a
    rate of penetration (``wob_kN``, ``rop_m_per_h``, whatever units they were read in)."""
    return "wob_kN" in table.columns and "rop_m_per_h" in table.columns


# ROM columns a measured table may lack, what is assumed, and why it does not bias the loop
_ROM_DEFAULTS = {
    "compliance": ("rigid", "no compliance column: every step is taken as drilled with a "
                            "rigid string (no pVARD setting)"),
    "ucs_mpa": (50.0, "no ucs_mpa column: the rock is taken as one strength (50 MPa, a "
                      "placeholder); a uniform UCS only rescales the fitted kappa"),
    "bit_diameter_mm": (100.0, "no bit_diameter_mm column: one bit size is assumed (100 mm, "
                               "a placeholder); a uniform size only rescales the fitted kappa"),
}


def complete_rom_columns(table):
    """Fill the ROM columns a measured drill-off table may lack, and say so.

    ``compliance`` (rigid), ``ucs_mpa`` and ``bit_diameter_mm`` (placeholders: with
    every constant fitted on the table a uniform value only rescales kappa, so the
    held-out errors do not depend on it) and ``rated_rpm`` (the measured ``rpm``:
    the rig's set-point is unknown). Only for a ROM fitted on the table itself: a
    calibrated ROM needs the real values.

    Returns
    -------
    (pandas.DataFrame, list of str)
        The table and one note per assumed column.

    Raises
    ------
    InputError
        Neither ``rated_rpm`` nor ``rpm``.
    """
    t = table.copy()
    notes = []
    for col, (value, why) in _ROM_DEFAULTS.items():
        if col not in t.columns:
            t[col] = value
            notes.append(why)
    if "rated_rpm" not in t.columns:
        if "rpm" not in t.columns:
            raise InputError("the drill-off table has neither 'rated_rpm' nor 'rpm' (rotary "
                             "speed); the ROM needs one")
        t["rated_rpm"] = pd.to_numeric(t["rpm"], errors="coerce")
        notes.append("no rated_rpm column: the measured rpm is taken as the set-point (so "
                     "rpm sag cannot be traced)")
    return t, notes
