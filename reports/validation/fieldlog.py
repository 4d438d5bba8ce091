"""The loop on a depth-indexed field log: ROP model vs measured ROP per depth interval.

A field (MWD / surface) log has one row per depth step (0.15 m on the Volve F-14
logs) and no runs or steps. `depth_log_table` turns it into intervals the loop can
use:

1. masking, by the lab reader's rules (`labdata.io.read_las`), reported per curve
   and never silent: the file's NULL value and non-finite values, the sentinels
   (-999.25, -9999), and the physically impossible negatives of the quantities in
   `labdata.nomenclature.NONNEGATIVE` (weight on bit, torque, rotary speed, ROP,
   flow, SPP, ECD: a surface WOB of -24 kkgf is a hook-load calibration artefact,
   not a weight); a zero ROP, which the log-ROP model cannot take, is masked too;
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
pressure, ECD, downhole rpm, stick-slip and shock indicators, gamma ray, pump
stroke rates, annulus pressure and temperature). Torque and the ROP curves are responses, not causes,
and are never candidates. Outlying intervals (final held-out residual beyond 3.5
robust standard deviations) are listed in the report, not removed.

`read_depth_log` reads a LAS 2.0 file through the lab's reader, `labdata.io.read_las`
(its mnemonic table `labdata.io.las.MNEMONICS`, the one unit table `labdata.units`,
the one nomenclature `labdata.nomenclature`: ROP5 -> ``rop_m_per_h``, SWOB [KKGF] ->
``wob_kN``, APRS_ARC -> ``bhp_psi``, CRPM_RT -> ``downhole_speed_rpm``, ATMP ->
``annulus_temperature_C``...), which masks the NULL value, the sentinels and the
impossible negatives of a depth-indexed log and says how many in its provenance; or a
CSV (``depth_m`` or ``depth_<unit>`` and curves named ``<quantity>_<unit>``, converted
by `reports.validation.tables.normalise_units`; the lab's text reader needs a time
column, which a field log has not), masked here by the same rules
(`labdata.io.las.mask_values`). The masked counts travel with the log in
``log.attrs["field_log"]``.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd

from labdata.errors import FormatError, InputError

from .tables import complete_rom_columns, normalise_units

__all__ = ["field_note", "read_depth_log", "mask_depth_log", "depth_log_table",
           "loop_field_log", "is_depth_log", "FIELD_EXCLUDE"]

# responses and bookkeeping of a field log: never candidates
FIELD_EXCLUDE = (r"^rop", r"^torque", r"^depth", r"^n_rows", r"^run$", r"^interval",
                 r"^valid_", r"^tool_", r"_se_")
# quantities whose second curves (a DMEA beside DEPT, a STOR beside TQA) are left out of
# the loop: bookkeeping or responses, which must not become candidates
_NOT_CANDIDATES = ("time", "depth", "rop", "torque")
# where the reader's masking travels with the log (DataFrame.attrs)
_ATTR = "field_log"


def _counts(info):
    """The loop's masked counts of one curve from `labdata.io.las.mask_values` info."""
    return {"sentinel": int(info.get("sentinel", 0)), "negative": int(info.get("negative", 0)),
            "non_finite": int(info.get("null", 0))}


def _quantity_of_mnemonic(mn):
    from labdata.io.las import MNEMONICS
    return next((q for q, mns in MNEMONICS.items() if mn in mns), None)


def _read_las(path):
    """The log of a depth-indexed LAS file through `labdata.io.read_las`: the data in
    canonical columns, the masked counts per column from the record's provenance
    (``masked``: sentinels and negatives, ``nulls``: the file's NULL values)."""
    from labdata.io import read_las
    from labdata.io.naming import parse_name
    from labdata.units import convert
    rec = read_las(path)
    prov = rec.provenance
    if prov.get("index") != "depth_mm":
        raise FormatError(path, f"the log is indexed by time ({prov.get('las_index')!r}); "
                          "the loop on a LAS file runs on a depth-indexed field log")
    data, mn_of, unit_text = rec.data, prov["las_mnemonics"], prov["las_curves"]
    out = {"depth_mm": data["depth_mm"].to_numpy(float)}
    mnemonics, masked, not_used = {}, {}, {}
    for c in data.columns:
        mn = mn_of.get(c, c)
        label = f"{mn} [{unit_text.get(mn, '')}]"
        if c == "depth_mm":
            continue
        q = _quantity_of_mnemonic(mn.split(":")[0].upper())
        own = parse_name(str(c))[0]
        if q in _NOT_CANDIDATES and (own is None or own.name != q):
            not_used[c] = f"{label}: a second {q} curve, left out of the loop"
            continue
        out[c] = data[c].to_numpy()
        mnemonics[c] = label
        info = dict(prov.get("masked", {}).get(mn, {}), null=prov.get("nulls", {}).get(mn, 0))
        masked[c] = _counts(info)
    conv = []
    for o in prov["original_columns"]:
        c = prov["column_map"].get(o)
        u_from = prov["original_units"].get(o)
        u_to = parse_name(str(c))[1] if c in out and c != "depth_mm" else None
        if u_from is None or u_to is None or o == c:
            continue
        f0 = float(convert(0.0, u_from, u_to.symbol, u_to.dimension))
        f1 = float(convert(1.0, u_from, u_to.symbol, u_to.dimension))
        if f0 == 0.0 and f1 == 1.0:
            continue  # the same unit spelt otherwise (degC -> C): no conversion
        conv.append({"original": o, "column": c, "unit_from": u_from,
                     "unit_to": u_to.symbol, "factor": f1 if f0 == 0.0 else None,
                     "note": ""})
    null = prov["las_well"].get("NULL")
    try:
        null = float(null) if null is not None else None
    except ValueError:
        null = None
    qc = [f"{f.code}: {f.message}" for f in rec.qc
          if f.severity == "warning" and f.code in ("las_header_line", "masked_values")]
    return pd.DataFrame(out), {"mnemonics": mnemonics, "null": null, "well": rec.meta.get("well"),
                               "masked": masked, "curves_not_used": not_used,
                               "reader_qc": qc, "conversions": conv,
                               "sha256": prov["sha256"]}   # the reader hashed the bytes


def mask_depth_log(log, null=None):
    """Mask a depth log's missing and impossible values by the lab reader's rules.

    The rules of `labdata.io.read_las` for a depth-indexed log
    (`labdata.io.las.mask_values`): the file's NULL value, infinities and NaN are
    missing (``non_finite``); the sentinels `labdata.io.las.SENTINELS` (-999.25 ...)
    are masked (``sentinel``); a negative value of a quantity that cannot be negative
    on bottom (`labdata.nomenclature.NONNEGATIVE`: WOB, torque, rpm, ROP, flow, SPP,
    ECD) is masked (``negative``).

    Parameters
    ----------
    log : pandas.DataFrame
        ``depth_m`` and curves named ``<quantity>_<unit>``.
    null : float, optional
        The file's NULL value.

    Returns
    -------
    (pandas.DataFrame, dict)
        The log with the masked values as NaN, and per numeric curve its counts
        ``{sentinel, negative, non_finite}``.
    """
    from labdata.io.las import mask_values
    from labdata.io.naming import parse_name
    out, masked = log.copy(), {}
    for c in log.columns:
        if c == "depth_m" or not pd.api.types.is_numeric_dtype(log[c]):
            continue
        x = log[c].to_numpy(float).copy()
        x[~np.isfinite(x)] = np.nan
        if null is not None:
            x[x == float(null)] = np.nan
        q = parse_name(str(c))[0]
        x, info = mask_values(x, q.name if q is not None else None, None)
        out[c] = x
        masked[c] = _counts(info)
    out.attrs = {}
    return out, masked


def read_depth_log(path):
    """A depth-indexed log from a CSV or LAS file, in the loop's units.

    Returns
    -------
    (pandas.DataFrame, dict)
        The log (``depth_m`` and curves in canonical units, the masked values NaN; the
        masked counts in ``log.attrs["field_log"]``) and provenance: ``source, sha256,
        mnemonics`` (LAS: column -> mnemonic [unit]), ``null``, ``conversions``,
        ``masked`` (column -> {sentinel, negative, non_finite}), ``curves_not_used``
        and ``reader_qc`` (LAS: the reader's warnings).

    Raises
    ------
    FileNotFoundError, FormatError
        No file; not a readable CSV/LAS, no depth column, an unknown unit, a LAS log
        indexed by time.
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
        from ..provenance import sha256_file
        prov = {"mnemonics": {}, "null": None, "curves_not_used": {}, "reader_qc": [],
                "sha256": sha256_file(p)}
    depth = next((c for c in log.columns if re.fullmatch(r"depth_(m|ft|mm|in)", str(c))),
                 None)
    if depth is None:
        raise FormatError(p, "no depth column (depth_m or depth_ft) in the log")
    from labdata.units import convert
    d_m = convert(pd.to_numeric(log[depth], errors="coerce").to_numpy(float),
                  depth.split("_", 1)[1], "m", "length")
    log = log.drop(columns=[depth])
    if "masked" not in prov:  # a CSV: converted here, masked by the reader's rules
        log, conv = normalise_units(log, str(p))
        log, prov["masked"] = mask_depth_log(log)
        prov["conversions"] = conv
    log.insert(0, "depth_m", d_m)
    prov.update(source=str(p), depth_column=depth)
    log.attrs[_ATTR] = {"masked": prov["masked"], "curves_not_used": prov["curves_not_used"],
                        "reader_qc": prov["reader_qc"]}
    return log, prov


def is_depth_log(table) -> bool:
    """A depth-indexed log: a depth column, no run/step structure."""
    cols = {str(c) for c in table.columns}
    return any(re.fullmatch(r"depth_(m|ft)", c) for c in cols) and not {"run", "step"} & cols


def depth_log_table(log, interval_m=5.0, block_m=50.0, null=None, min_valid=0.5,
                    where="log", masked=None):
    """Intervals of a depth log for the loop, with the masking reported.

    Parameters
    ----------
    log : pandas.DataFrame
        ``depth_m`` and curves in the loop's units: from `read_depth_log` (masked by
        the reader, the counts in ``log.attrs["field_log"]``) or as made (masked here,
        `mask_depth_log`).
    interval_m : float
        Interval length. [m]
    block_m : float
        Held-out block length (the cross-validation groups). [m]
    null : float, optional
        The file's NULL value (for a log not yet masked).
    min_valid : float
        Least fraction of an interval's rows valid in ROP, WOB and rpm. [-]
    where : str
        The file, for messages.
    masked : dict, optional
        The masking already done (column -> {sentinel, negative, non_finite}, counts
        of rows); default ``log.attrs["field_log"]["masked"]``, else the log is masked
        here.

    Returns
    -------
    (pandas.DataFrame, dict)
        One row per interval: ``depth_m`` (interval middle), ``depth_top_m``,
        ``interval``, ``run`` (the depth block, the held-out group), ``n_rows``,
        ``cum_depth_m`` and the median of every curve; and the report: ``rows``,
        ``masked`` (curve -> {sentinel, negative, non_finite}, and ``zero`` for a zero
        ROP, which the loop's log-ROP model cannot take), ``intervals``,
        ``intervals_dropped`` (too few valid rows), ``blocks``, ``interval_m``,
        ``block_m``, ``curves_not_used`` and ``reader_qc`` (LAS: second curves of
        depth, ROP or torque left out; the reader's warnings).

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
    carried = log.attrs.get(_ATTR) or {}
    if masked is None:
        masked = carried.get("masked")
    if masked is None:
        log, masked = mask_depth_log(log, null)
    masked = {c: dict(v) for c, v in masked.items()}
    d = log["depth_m"].to_numpy(float)
    ok_depth = np.isfinite(d)
    t = log.loc[ok_depth].reset_index(drop=True)
    d = d[ok_depth]
    curves = {c: t[c].to_numpy(float) for c in t.columns
              if c != "depth_m" and pd.api.types.is_numeric_dtype(t[c])}
    rop = curves["rop_m_per_h"].copy()
    zero = rop == 0.0
    if zero.any():
        rop[zero] = np.nan
        curves["rop_m_per_h"] = rop
        masked.setdefault("rop_m_per_h", {})["zero"] = int(zero.sum())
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
              "block_m": float(block_m), "top_m": top, "bottom_m": float(np.max(d)),
              "curves_not_used": dict(carried.get("curves_not_used", {})),
              "reader_qc": list(carried.get("reader_qc", []))}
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
                   candidates=None, where="log", masked=None, **kwargs):
    """The validation loop on a depth-indexed field log.

    Parameters
    ----------
    log : pandas.DataFrame
        ``depth_m`` and curves in the loop's units (`read_depth_log`).
    interval_m, block_m : float
        Interval and held-out block lengths (`depth_log_table`). [m]
    null : float, optional
        The file's NULL value (for a log not yet masked).
    min_coverage : float
        Least fraction of intervals a curve must cover to be a candidate; an interval
        lacking a candidate curve is dropped (both reported). [-]
    candidates : list of str, optional
        Physical candidate names and/or ``generic`` (default all).
    masked : dict, optional
        The masking already done (`depth_log_table`).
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
    table, report = depth_log_table(log, interval_m, block_m, null, where=where,
                                    masked=masked)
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


# field curves with a known mechanism, by the canonical column names of
# labdata.nomenclature (APRS_ARC / DHAP -> bhp_psi, CRPM_RT -> downhole_speed_rpm):
# (column prefix, sign of d ROP / d curve, mechanism)
_MECHANISMS = (
    ("ecd", -1, "chip hold-down: a denser circulating mud column presses the chips down"),
    ("bhp", -1, "chip hold-down by the bottom-hole (annulus) pressure"),
    ("flow", +1, "hole cleaning: more flow clears the cuttings from under the bit"),
    ("pump_rate", +1, "hole cleaning: the pump stroke rate sets the flow"),
    ("stick_slip", -1, "stick-slip: torsional vibration lowers the mean depth of cut"),
    ("shock", -1, "shocks: axial and lateral vibration waste energy and damage cutters"),
    ("downhole_speed", +1, "downhole rotary speed: more revolutions per hour"),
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
      trend with depth (formation, compaction, bit wear), not that variable's physics
      (a physical candidate: by the curves it reads, bhp_holddown by ``bhp_psi``,
      bit_wear by ``cum_depth_m``);
    - three or more outlying intervals at the same ROP (within 5 %): a controlled
      drilling rate, which no bit-rock model should explain;
    - a curve with a known mechanism (`_MECHANISMS`: ECD and annular pressure hold the
      chips down, flow cleans, stick-slip and shocks waste energy...): whether the
      fitted sign agrees.
    """
    from .candidates import drilling_candidates
    needs = {c.name: c.needs for c in drilling_candidates() if c.needs}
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
            for col in needs.get(n, (n,)):  # a physical candidate: the curves it reads
                if col in table.columns and pd.api.types.is_numeric_dtype(table[col]):
                    v = table[col].to_numpy(float)
                    if np.std(v) > 0 and abs(np.corrcoef(v, depth)[0, 1]) >= 0.95:
                        trend.append(n)
                        break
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
