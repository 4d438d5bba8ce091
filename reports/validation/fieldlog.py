"""The loop on a depth-indexed field log: ROP model vs measured ROP per depth interval.

A field (MWD / surface) log has one row per depth step (0.15 m on the Volve F-14
logs) and no runs or steps. `depth_log_table` turns it into intervals the loop can
use:

1. masking, reported per curve and never silent: the file's null value and
   sentinels (-999.25, -9999), non-finite values, and physically impossible
   negatives of weight on bit, torque, rotary speed, flow and ROP (a surface WOB
   of -24 kkgf is a hook-load calibration artefact, not a weight);
2. intervals of ``interval_m`` (default 5 m): the median of each curve over its
   valid rows; an interval with fewer than half of its rows valid in ROP, WOB or
   rpm is dropped and counted;
3. depth blocks of ``block_m`` (default 50 m) as the held-out groups: the loop's
   cross-validation holds out whole blocks, so neighbouring intervals (whose
   formation, bit state and noise are correlated) do not leak into each other's
   predictions;
4. ``cum_depth_m``: depth drilled since the top of the log (the bit's wear state
   when one bit drilled the section).

`loop_field_log` then runs the loop with the bit-rock ROM fitted on the log itself
(no UCS and no bit size in the file: a uniform value only rescales the fitted
constant; rated rpm = the surface rpm; a rigid string), the physical candidates
that apply and a generic candidate for every other curve (flow, standpipe
pressure, ECD, downhole rpm, stick-slip and shock indicators, gamma ray, annular
pressure and temperature). Torque and the ROP curves are responses, not causes,
and are never candidates. Outlying intervals (final held-out residual beyond 3.5
robust standard deviations) are listed in the report, not removed.

`read_depth_log` reads a CSV (``depth_m`` or ``depth_<unit>`` and curves named
``<quantity>_<unit>``) or a LAS 2.0 file with lasio; LAS mnemonics are mapped by
`FIELD_MNEMONICS` (Volve: ROP5 m/h, SWOB kkgf, TQA kN m, RPM, TFLO L/min, SPPA bar,
ECD g/cm3, CRPM_RT, STICK_RT, SHK*, GR...) and units by `LAS_UNIT_SYMBOLS`; every
column then goes through `reports.validation.tables.normalise_units`.
"""
from __future__ import annotations

import hashlib
import re
from pathlib import Path

import numpy as np
import pandas as pd

from labdata.errors import FormatError, InputError

from .tables import complete_rom_columns, normalise_units

__all__ = ["field_note", "FIELD_MNEMONICS", "LAS_UNIT_SYMBOLS", "SENTINELS", "read_depth_log",
           "depth_log_table", "loop_field_log", "is_depth_log", "FIELD_EXCLUDE"]

# LAS mnemonic -> column stem (the unit is appended from the curve's unit)
FIELD_MNEMONICS = {
    "ROP5": "rop", "ROP": "rop", "ROPA": "rop", "SWOB": "wob", "WOB": "wob", "WOBA": "wob",
    "TQA": "torque", "STOR": "torque", "RPM": "rpm", "SRPM": "rpm", "TFLO": "flow",
    "MFIA": "flow", "SPPA": "spp", "SPP": "spp", "ECD": "ecd", "ECD_ARC": "ecd",
    "CRPM_RT": "dh_rpm", "STICK_RT": "stick_slip_rpm", "TRPM_RT": "turbine_rpm",
    "SHKRSK_RT": "shock_risk", "SHK2_RT": "shock_level", "SHK_ISONIC_RT": "shock_isonic",
    "PDSHKRSK": "shock_risk_powerdrive", "SHKPK_RT": "shock_peak",
    "APRS_ARC": "annular_pressure", "DHAP": "annular_pressure",
    "ATMP": "annular_temperature", "DHAT": "annular_temperature",
    "ARC_GR_UNC_RT": "gamma_ray", "ARC_GR_RT": "gamma_ray", "GRMA_ECO_RT": "gamma_ray",
    "GR": "gamma_ray",
}
# LAS unit text (upper case) -> labdata.units symbol ('' = dimensionless, no suffix)
LAS_UNIT_SYMBOLS = {
    "M/HR": "m_per_h", "M/H": "m_per_h", "FT/HR": "ft_per_h", "FT/H": "ft_per_h",
    "KKGF": "kkgf", "KLBF": "klbf", "KN": "kN", "TF": "tf", "KMN": "kNm", "KN.M": "kNm",
    "KNM": "kNm", "KFT.LBF": "kftlb", "RPM": "rpm", "LPM": "lpm", "L/MIN": "lpm", "GPM": "gpm",
    "BAR": "bar", "PSI": "psi", "KPA": "kPa", "SG": "g_cm3", "G/C3": "g_cm3", "G/CC": "g_cm3",
    "DEGC": "C", "DEGF": "F", "M": "m", "FT": "ft", "GAPI": "", "G": "gn", "----": "", "": "",
}
SENTINELS = (-999.25, -999.0, -9999.0, -99999.0)
# curves that must not be negative (masked when they are)
_NON_NEGATIVE = ("wob_kN", "torque_Nm", "rpm", "flow_gpm", "rop_m_per_h", "spp_psi")
# responses and bookkeeping of a field log: never candidates
FIELD_EXCLUDE = (r"^rop", r"^torque", r"^depth", r"^n_rows", r"^run$", r"^interval",
                 r"^valid_", r"^tool_", r"_se_")


def _sha256(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _read_las(path):
    import lasio
    try:
        las = lasio.read(str(path), ignore_header_errors=True)
    except Exception as exc:  # noqa: BLE001 - lasio raises many types
        raise FormatError(path, f"not a readable LAS file: {str(exc).splitlines()[0]}") \
            from None
    df = las.df()
    depth_curve = las.curves[0]
    unit = LAS_UNIT_SYMBOLS.get(depth_curve.unit.strip().upper())
    if unit not in ("m", "ft"):
        raise FormatError(path, f"index curve {depth_curve.mnemonic!r} has unit "
                          f"{depth_curve.unit!r}; expected a depth in M or FT")
    out = {f"depth_{unit}": df.index.to_numpy(float)}
    mnemonics = {}
    for c in las.curves[1:]:
        mn = c.mnemonic.split(":")[0].strip().upper()
        stem = FIELD_MNEMONICS.get(mn)
        if stem is None:
            continue
        sym = LAS_UNIT_SYMBOLS.get(c.unit.strip().upper())
        if sym is None:
            raise FormatError(path, f"curve {c.mnemonic!r}: unknown unit {c.unit!r} (known: "
                              f"{', '.join(k for k in LAS_UNIT_SYMBOLS if k)})")
        name = stem if (not sym or stem.endswith(sym) or stem == sym) else f"{stem}_{sym}"
        if name in out:  # a second curve of the same quantity: keep the first
            continue
        out[name] = df[c.mnemonic].to_numpy(float)
        mnemonics[name] = f"{c.mnemonic} [{c.unit}]"
    null = las.well["NULL"].value if "NULL" in las.well else None
    return pd.DataFrame(out), {"mnemonics": mnemonics, "null": null,
                               "well": str(las.well["WELL"].value) if "WELL" in las.well
                               else None}


def read_depth_log(path):
    """A depth-indexed log from a CSV or LAS file, in the loop's units.

    Returns
    -------
    (pandas.DataFrame, dict)
        The log (``depth_m`` and curves, converted by `normalise_units`) and
        provenance: ``source, sha256, mnemonics`` (LAS: column -> mnemonic [unit]),
        ``null``, ``conversions``.

    Raises
    ------
    FileNotFoundError, FormatError
        No file; not a readable CSV/LAS, no depth column, an unknown unit.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    if p.suffix.lower() == ".las":
        log, prov = _read_las(p)
    else:
        try:
            log = pd.read_csv(p, comment="#")
        except (pd.errors.ParserError, UnicodeDecodeError, pd.errors.EmptyDataError) as exc:
            raise FormatError(p, f"not a readable CSV table: {str(exc).splitlines()[0]}") \
                from None
        prov = {"mnemonics": {}, "null": None}
    depth = next((c for c in log.columns if re.fullmatch(r"depth_(m|ft|mm|in)", str(c))),
                 None)
    if depth is None:
        raise FormatError(p, "no depth column (depth_m or depth_ft) in the log")
    from labdata.units import convert
    d_m = convert(pd.to_numeric(log[depth], errors="coerce").to_numpy(float),
                  depth.split("_", 1)[1], "m", "length")
    log = log.drop(columns=[depth])
    log, conv = normalise_units(log, str(p))
    log.insert(0, "depth_m", d_m)
    prov.update(source=str(p), sha256=_sha256(p), conversions=conv,
                depth_column=depth)
    return log, prov


def is_depth_log(table) -> bool:
    """A depth-indexed log: a depth column, no run/step structure."""
    cols = {str(c) for c in table.columns}
    return any(re.fullmatch(r"depth_(m|ft)", c) for c in cols) and not {"run", "step"} & cols


def depth_log_table(log, interval_m=5.0, block_m=50.0, null=None, min_valid=0.5,
                    where="log"):
    """Intervals of a depth log for the loop, with the masking reported.

    Parameters
    ----------
    log : pandas.DataFrame
        ``depth_m`` and curves in the loop's units (`read_depth_log`).
    interval_m : float
        Interval length. [m]
    block_m : float
        Held-out block length (the cross-validation groups). [m]
    null : float, optional
        The file's null value (masked with `SENTINELS`).
    min_valid : float
        Least fraction of an interval's rows valid in ROP, WOB and rpm. [-]
    where : str
        The file, for messages.

    Returns
    -------
    (pandas.DataFrame, dict)
        One row per interval: ``depth_m`` (interval middle), ``depth_top_m``,
        ``interval``, ``run`` (the depth block, the held-out group), ``n_rows``,
        ``cum_depth_m`` and the median of every curve; and the report: ``rows``,
        ``masked`` (curve -> {sentinel, negative, non_finite}), ``intervals``,
        ``intervals_dropped`` (too few valid rows), ``blocks``, ``interval_m``,
        ``block_m``.

    Raises
    ------
    InputError
        A missing ROP, WOB or rpm curve; a non-positive interval or block; fewer than
        3 depth blocks.
    """
    if not (interval_m > 0 and block_m >= interval_m):
        raise InputError(f"interval_m {interval_m!r} and block_m {block_m!r}: expected "
                         "0 < interval <= block")
    need = ("rop_m_per_h", "wob_kN", "rpm")
    miss = [c for c in need if c not in log.columns]
    if miss:
        raise InputError(f"{where}: the depth log has no {miss} curve(s) (columns: "
                         f"{', '.join(map(str, log.columns))})")
    d = log["depth_m"].to_numpy(float)
    ok_depth = np.isfinite(d)
    t = log.loc[ok_depth].reset_index(drop=True)
    d = d[ok_depth]
    sentinels = set(SENTINELS) | ({float(null)} if null is not None else set())
    masked, curves = {}, {}
    for c in t.columns:
        if c == "depth_m" or not pd.api.types.is_numeric_dtype(t[c]):
            continue
        v = t[c].to_numpy(float).copy()
        sent = np.isin(v, list(sentinels))
        v[sent] = np.nan
        nonfin = ~np.isfinite(v) & ~sent
        neg = np.zeros(len(v), bool)
        if c in _NON_NEGATIVE:
            neg = np.isfinite(v) & (v < 0)
            if c == "rop_m_per_h":
                neg |= np.isfinite(v) & (v == 0)
            v[neg] = np.nan
        masked[c] = {"sentinel": int(sent.sum()), "negative": int(neg.sum()),
                     "non_finite": int(nonfin.sum())}
        curves[c] = v
    top = float(np.min(d))
    idx = np.floor((d - top) / interval_m).astype(int)
    frame = pd.DataFrame(curves)
    frame["_i"] = idx
    med = frame.groupby("_i").median()
    counts = frame.groupby("_i").size()
    valid = frame[list(need)].notna().all(axis=1).groupby(frame["_i"]).mean()
    keep = valid.index[valid >= min_valid]
    med = med.loc[keep]
    out = pd.DataFrame({"interval": keep.to_numpy(int)})
    out["depth_top_m"] = top + out["interval"] * interval_m
    out["depth_m"] = out["depth_top_m"] + interval_m / 2
    out["n_rows"] = counts.loc[keep].to_numpy(int)
    block = np.floor((out["depth_top_m"] - top) / block_m).astype(int)
    out["run"] = [f"block-{b:03d}" for b in block]
    out["cum_depth_m"] = out["depth_m"] - top
    for c in med.columns:
        out[c] = med[c].to_numpy(float)
    n_blocks = out["run"].nunique()
    if n_blocks < 3:
        raise InputError(f"{where}: {n_blocks} depth block(s) of {block_m} m; the held-out "
                         "error needs at least 3 (give a shorter block_m)")
    report = {"rows": int(len(log)), "rows_without_depth": int((~ok_depth).sum()),
              "masked": {k: v for k, v in masked.items() if any(v.values())},
              "intervals": int(len(out)), "intervals_dropped": int(len(valid) - len(keep)),
              "blocks": int(n_blocks), "interval_m": float(interval_m),
              "block_m": float(block_m), "top_m": top, "bottom_m": float(np.max(d))}
    return out, report


def _coverage_filter(table, exclude, min_coverage):
    """Curves present in too few intervals are no candidates (reported); intervals lacking
    one of the remaining candidate curves are dropped (counted)."""
    import re as _re
    dropped_curves, cand = {}, []
    for c in table.columns:
        if any(_re.search(p, str(c)) for p in exclude) or c in (
                "wob_kN", "rpm", "cum_depth_m", "depth_top_m"):
            continue
        if not pd.api.types.is_numeric_dtype(table[c]):
            continue
        cov = float(table[c].notna().mean())
        if cov < min_coverage:
            dropped_curves[c] = cov
        else:
            cand.append(c)
    t = table.drop(columns=list(dropped_curves))
    ok = t[cand].notna().all(axis=1) if cand else pd.Series(True, index=t.index)
    return t.loc[ok].reset_index(drop=True), dropped_curves, int((~ok).sum())


def loop_field_log(log, interval_m=5.0, block_m=50.0, null=None, min_coverage=0.8,
                   candidates=None, where="log", **kwargs):
    """The validation loop on a depth-indexed field log.

    Parameters
    ----------
    log : pandas.DataFrame
        ``depth_m`` and curves in the loop's units (`read_depth_log`).
    interval_m, block_m : float
        Interval and held-out block lengths (`depth_log_table`). [m]
    null : float, optional
        The file's null value.
    min_coverage : float
        Least fraction of intervals a curve must cover to be a candidate; an interval
        lacking a candidate curve is dropped (both reported). [-]
    candidates : list of str, optional
        Physical candidate names and/or ``generic`` (default all).
    **kwargs
        Passed to `reports.validation.loop.close_loop`.

    Returns
    -------
    (LoopResult, pandas.DataFrame, dict)
        The loop, the interval table it ran on, and the field report (masking,
        intervals, blocks, curves without enough coverage, outlying intervals with
        their depth and held-out residual in m/h, the ROM's assumptions).
    """
    from .candidates import drilling_candidates
    from .loop import _select, close_loop
    from .rom import BitRockROM
    table, report = depth_log_table(log, interval_m, block_m, null, where=where)
    table, thin, n_gap = _coverage_filter(table, FIELD_EXCLUDE, min_coverage)
    if table["run"].nunique() < 3:
        raise InputError(f"{where}: fewer than 3 depth blocks left after dropping intervals "
                         "without every candidate curve")
    table, notes = complete_rom_columns(table)
    lib = drilling_candidates()
    if candidates is not None:
        lib = _select(lib, candidates)
        kwargs.setdefault("generic", "generic" in candidates)
    kwargs.setdefault("exclude", FIELD_EXCLUDE)
    kwargs.setdefault("groups", "run")
    kwargs.setdefault("n_folds", 10)
    kwargs.setdefault("target_gain", True)
    kwargs.setdefault("order", table["depth_m"].to_numpy(float))
    res = close_loop(BitRockROM(target="rop_m_per_h"), table, lib, **kwargs)
    r = res.y - res.cv_pred_final
    mad = 1.4826 * float(np.median(np.abs(r - np.median(r))))
    out = np.flatnonzero(np.abs(r - np.median(r)) > 3.5 * mad) if mad > 0 else np.array([], int)
    report.update(curves_without_coverage={k: round(v, 3) for k, v in thin.items()},
                  intervals_missing_a_candidate_curve=n_gap, intervals_used=int(len(table)),
                  assumptions=notes,
                  outliers=[{"depth_m": float(table["depth_m"].iloc[i]),
                             "rop_m_per_h": float(res.y[i]),
                             "residual_m_per_h": float(r[i])} for i in out])
    for m in notes:
        if m not in res.messages:
            res.messages.append(m)
    report["note"] = field_note(res, table, report)
    return res, table, report


# field curves with a known mechanism: (column prefix, sign of d ROP / d curve, mechanism)
_MECHANISMS = (
    ("ecd", -1, "chip hold-down: a denser circulating mud column presses the chips down"),
    ("annular_pressure", -1, "chip hold-down by the bottom-hole pressure"),
    ("flow", +1, "hole cleaning: more flow clears the cuttings from under the bit"),
    ("stick_slip", -1, "stick-slip: torsional vibration lowers the mean depth of cut"),
    ("shock", -1, "shocks: axial and lateral vibration waste energy and damage cutters"),
    ("dh_rpm", +1, "downhole rotary speed: more revolutions per hour"),
    ("gamma_ray", 0, "lithology: gamma ray separates shale from sand, a formation effect"),
)


def _mechanism_words(name, fit):
    for prefix, sign, why in _MECHANISMS:
        if name.startswith(prefix):
            beta = fit.params.get(f"beta_{name}") if fit is not None else None
            if beta is None or sign == 0:
                return f"{name}: {why}; credible"
            if np.sign(beta) == sign:
                return f"{name}: {why}; the sign agrees, credible"
            return f"{name}: {why}, but the fitted sign is the opposite: not credible"
    return None


def field_note(res, table, report) -> str:
    """The closing note: what the loop found on a field log and whether it is physically
    credible, by rules that a reader can check.

    - nothing found: what the log lacks (rock strength, lithology), so the residual
      left is most likely formation;
    - an effect that passed on log ROP but lowers the held-out RMSE in m/h by less than
      ``min_gain``: it acts on a few slow intervals, not on the log as a whole;
    - a named variable that follows depth (|r| >= 0.95 with depth: annular pressure and
      temperature rise with depth by hydrostatics and the geothermal gradient): a
      trend with depth (formation, compaction, bit wear), not that variable's physics;
    - three or more outlying intervals at the same ROP (within 5 %): a controlled
      drilling rate, which no bit-rock model should explain;
    - a curve with a known mechanism (`_MECHANISMS`: ECD and annular pressure hold the
      chips down, flow cleans, stick-slip and shocks waste energy...): whether the
      fitted sign agrees.
    """
    y = res.y
    parts = [f"held-out RMSE {res.error_initial.rmse:.3g} -> {res.error_final.rmse:.3g} m/h "
             f"(median ROP {np.median(y):.3g} m/h)"]
    min_gain = res.settings.get("min_gain", 0.1)
    depth = table["depth_m"].to_numpy(float)
    if not res.found:
        parts.append("no curve of the log explains the residual; the log carries neither "
                     "the rock's strength nor its lithology beyond gamma ray, so what is left "
                     "is most likely formation, which a bit-rock model with one rock cannot "
                     "predict")
    for it in res.iterations:
        if it.effect is None:
            continue
        g = 1.0 - it.error_after.rmse / it.error_before.rmse
        words = [f"{it.named}: held-out RMSE in m/h lower by {100 * g:.0f} % (on log ROP "
                 f"by {100 * it.cv_gain:.0f} %)"]
        if g < min_gain:
            words.append(f"in m/h that is below the {100 * min_gain:.0f} % the loop acts on: "
                         "the gain on log ROP does not carry over to the rate as drilled, so "
                         "it is not a credible effect on ROP")
        elif it.kind == "generic":
            m = _mechanism_words(it.effect.split(":", 1)[1], res.fit)
            if m:
                words.append(m)
        trend = []
        for n in (it.named or "").split(" or "):
            col = "cum_depth_m" if n == "bit_wear" else n
            if col in table.columns and pd.api.types.is_numeric_dtype(table[col]):
                v = table[col].to_numpy(float)
                if np.std(v) > 0 and abs(np.corrcoef(v, depth)[0, 1]) >= 0.95:
                    trend.append(n)
        if trend:
            words.append(f"{', '.join(trend)} follow(s) depth (|r| >= 0.95): annular pressure "
                         "and temperature rise with depth by hydrostatics and the geothermal "
                         "gradient, so this is a trend with depth (formation, compaction or "
                         "bit wear), not the physics of those curves; not credible as named")
        parts.append("; ".join(words))
    rops = np.array([o["rop_m_per_h"] for o in report.get("outliers", [])])
    if len(rops) >= 3:
        ref = np.median(rops)
        near = int(np.sum(np.abs(rops - ref) <= 0.05 * ref))
        if near >= 3:
            parts.append(f"{near} outlying intervals sit at the same ROP (about {ref:.3g} m/h, "
                         "far below the model): a controlled drilling rate (ROP limited by the "
                         "driller), which the model cannot and should not explain")
    return ". ".join(parts)
