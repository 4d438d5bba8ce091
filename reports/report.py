"""One call from a campaign folder to a complete, reproducible report.

`build_report` loads a campaign (`labdata.campaign.load_campaign`), builds every section
its data allows (`reports.sections`), and writes::

    OUT/report.html        self-contained: figures inline, sortable tables, no network
    OUT/tables/*.csv       every table, all rows, floats in one fixed format
    OUT/figures/*.png|svg  every figure
    OUT/provenance.json    versions, configuration, seeds, SHA-256 of every input file,
                           command line, time, section status and the CSV hashes

Reproducibility: the tables hold no time stamps and no absolute paths (campaign files
are named relative to the campaign folder) and floats are printed with one format
(``[report] float_format``), so the same inputs, configuration and package versions
give byte-identical CSV files; provenance.json records each CSV's SHA-256 to check it.

A section that cannot be built -- its analysis package missing, its data absent, or an
unexpected failure -- is kept in the report with the reason, and listed at the top under
"What this report could not show"; one bad file or analysis never loses the rest.
"""
from __future__ import annotations

import io
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from labdata import jsonio
from labdata.errors import BitrockError, InputError

from .config import SECTION_KEYS, load_config, make_config
from .html import format_frame, render_report
from .provenance import collect_provenance, sha256_file
from .sections import section_module
from .sections.content import Section, unavailable
from .sections.context import ReportContext

__all__ = ["ReportResult", "build_report", "run_demo_report", "REPORT_NAME",
           "PROVENANCE_NAME"]

REPORT_NAME = "report.html"
PROVENANCE_NAME = "provenance.json"
_MODULE_OF = {"damper": "damper", "acoustic": "acoustic", "dem": "dem"}


@dataclass
class ReportResult:
    """What `build_report` wrote.

    Attributes
    ----------
    out_dir, html, provenance : pathlib.Path
        The output folder, ``report.html`` and ``provenance.json``.
    tables : dict of str to pathlib.Path
        Table name -> CSV file.
    figures : list of pathlib.Path
        Figure files (PNG and SVG).
    sections : list of Section
        The sections, in order, with their status (``ok``, ``partial``, ``unavailable``,
        ``error``).
    gaps : list of str
        What the report could not show, and why.
    failures : list of (str, str)
        Campaign files that failed to load, with the reason.
    timings : dict of str to float
        Seconds spent on each section (analysis and figures). [s]
    highlights : list of str
        The "Key results" lines at the top of the report.
    """

    out_dir: Path
    html: Path
    provenance: Path
    tables: dict = field(default_factory=dict)
    figures: list = field(default_factory=list)
    sections: list = field(default_factory=list)
    gaps: list = field(default_factory=list)
    failures: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)
    highlights: list = field(default_factory=list)

    @property
    def status(self) -> dict:
        """Section key -> status."""
        return {s.key: s.status for s in self.sections}


def _resolve_config(config):
    if config is None:
        return make_config(), None
    if isinstance(config, dict):
        return make_config(config), None
    return load_config(config), Path(config)


def _prepare_out(out: Path, campaign: Path) -> None:
    out_r, camp_r = out.resolve(), campaign.resolve()
    if out_r == camp_r or camp_r in out_r.parents:
        raise InputError(f"{out}: the report folder must not lie inside the campaign folder "
                         f"{campaign} (its files would become part of the campaign)")
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()):
        if not (out / PROVENANCE_NAME).is_file():
            raise InputError(f"{out}: folder is not empty and holds no earlier report "
                             f"({PROVENANCE_NAME}); choose a new or empty folder")
        # an earlier report: replace what a report writes, leave anything else alone
        for sub in ("tables", "figures"):
            if (out / sub).is_dir():
                shutil.rmtree(out / sub)
        for name in (REPORT_NAME, PROVENANCE_NAME):
            (out / name).unlink(missing_ok=True)
    (out / "tables").mkdir(parents=True, exist_ok=True)
    (out / "figures").mkdir(parents=True, exist_ok=True)


def _build_section(key, ctx) -> Section:
    try:
        mod = section_module(key)
    except ModuleNotFoundError as exc:  # pragma: no cover - the section modules are ours
        return unavailable(key, key, f"section module missing: {exc}")
    try:
        return mod.build(ctx)
    except ModuleNotFoundError as exc:
        pkg = exc.name or "?"
        return unavailable(key, mod.TITLE, f"the analysis package {pkg!r} is not available "
                           f"in this installation ({exc})")
    except BitrockError as exc:
        sec = unavailable(key, mod.TITLE, f"the analysis stopped on the data: {exc}")
        return sec
    except Exception as exc:  # a bug in one analysis must not lose the whole report
        sec = unavailable(key, mod.TITLE, f"unexpected {type(exc).__name__} while building "
                          f"the section: {exc}")
        sec.status = "error"
        return sec


def _save_outputs(sec: Section, out: Path, cfg: dict, used: dict, result: ReportResult):
    from .sections.content import FigureBlock, Table, Text
    rep = cfg["report"]
    kept = []
    for block in sec.blocks:
        if isinstance(block, Table):
            name = _unique(block.name, used["tables"])
            rel = f"tables/{name}.csv"
            text = format_frame(block.frame, rep["float_format"]).to_csv(index=False,
                                                                         lineterminator="\n")
            (out / rel).write_text(text, encoding="utf-8")
            block.csv_path = rel
            result.tables[name] = out / rel
        elif isinstance(block, FigureBlock):
            try:
                _save_figure(block, out, rep, used, result)
            except Exception as exc:  # one figure that cannot be drawn must not cost the rest
                msg = f"figure {block.name} could not be drawn: {type(exc).__name__}: {exc}"
                sec.gaps.append(msg)
                block = Text(f"Not available: {msg}", "warn")
                if sec.status == "ok":
                    sec.status = "partial"
            finally:
                if getattr(block, "figure", None) is not None:
                    _close(block.figure)
                    block.figure = None
        kept.append(block)
    sec.blocks = kept


def _save_figure(block, out, rep, used, result):
    name = _unique(block.name, used["figures"])
    fig = block.figure
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=rep["dpi"], bbox_inches="tight")
    block.png = buf.getvalue()
    for fmt in rep["figure_formats"]:
        rel = f"figures/{name}.{fmt}"
        if fmt == "png":
            (out / rel).write_bytes(block.png)
        else:
            # no date in the SVG metadata: the same inputs give the same file
            fig.savefig(out / rel, format=fmt, bbox_inches="tight", metadata={"Date": None})
        block.paths.append(rel)
        result.figures.append(out / rel)


def _close(fig):
    # figures made with pyplot (acoustic.figures) stay registered until closed
    import matplotlib.pyplot as plt
    plt.close(fig)


def _unique(name, used):
    base, k = "".join(c if c.isalnum() or c in "-_." else "_" for c in str(name)), 2
    out = base
    while out in used:
        out, k = f"{base}_{k}", k + 1
    used.add(out)
    return out


def _steps(keys, progress):
    if not progress or not sys.stderr.isatty():
        return keys
    from tqdm import tqdm
    return tqdm(keys, desc="report", file=sys.stderr, unit="section")


def build_report(campaign_dir, out_dir, config=None, progress=True, *, argv=None
                 ) -> ReportResult:
    """Load a campaign, run every analysis its data allows and write the report.

    Parameters
    ----------
    campaign_dir : str or path
        Campaign folder (any mix of lab files; see `labdata.campaign.load_campaign`).
    out_dir : str or path
        Output folder: created if missing; it may hold an earlier report, whose files are
        replaced; any other non-empty folder is refused.
    config : None, dict, str or path
        Configuration: the defaults, a dict of overrides (``{"report": {...}}``) or a TOML
        file (`reports.config`).
    progress : bool
        Progress bars on stderr (only when stderr is a terminal).
    argv : list of str, optional
        Command line recorded in the provenance; default ``sys.argv``.

    Returns
    -------
    ReportResult

    Raises
    ------
    InputError
        ``campaign_dir`` is not a folder, ``out_dir`` lies inside it or is a non-empty
        folder without an earlier report, or a bad configuration (`ConfigError`).
    """
    from labdata.campaign import load_campaign

    cfg, cfg_path = _resolve_config(config)
    camp_dir, out = Path(campaign_dir), Path(out_dir)
    if not camp_dir.is_dir():
        raise InputError(f"{campaign_dir}: campaign folder not found (or not a folder)")
    _prepare_out(out, camp_dir)
    if progress:
        print(f"bitrock report: loading {camp_dir}", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    campaign = load_campaign(camp_dir)
    ctx = ReportContext(campaign, cfg, camp_dir, out, progress)
    result = ReportResult(out, out / REPORT_NAME, out / PROVENANCE_NAME,
                          failures=list(campaign.failures))
    result.timings["load"] = time.perf_counter() - t0
    wanted = [k for k in SECTION_KEYS if k in cfg["report"]["sections"]]
    used = {"tables": set(), "figures": set()}  # names taken, per folder
    if progress:
        print(f"bitrock report: {len(campaign.records)} records, {len(campaign.failures)} "
              f"failed to load ({result.timings['load']:.1f} s)", file=sys.stderr, flush=True)
    lines_out = progress and not sys.stderr.isatty()  # a log, not a terminal: one line each
    for i, key in enumerate(_steps(wanted, progress), 1):
        if lines_out:
            print(f"bitrock report: [{i}/{len(wanted)}] {key} ...", file=sys.stderr,
                  flush=True)
        if key == "provenance":
            ctx.results["provenance"] = collect_provenance(
                camp_dir, cfg, config_path=cfg_path, argv=argv,
                manifest=ctx.results.get("manifest"), dem_table=ctx.results.get("dem_source"))
        t0 = time.perf_counter()
        sec = _build_section(key, ctx)
        _save_outputs(sec, out, cfg, used, result)
        result.timings[key] = time.perf_counter() - t0
        result.sections.append(sec)
        if lines_out:
            print(f"bitrock report: [{i}/{len(wanted)}] {key}: {sec.status} "
                  f"({result.timings[key]:.1f} s)", file=sys.stderr, flush=True)
        lines = ([sec.reason] if sec.status in ("unavailable", "error") else []) + sec.gaps
        for g in dict.fromkeys(lines):  # once each, in order
            result.gaps.append(f"{sec.title}: {g}")

    prov = ctx.results.get("provenance") or collect_provenance(
        camp_dir, cfg, config_path=cfg_path, argv=argv, manifest=ctx.results.get("manifest"),
        dem_table=ctx.results.get("dem_source"))
    prov["sections"] = [{"key": s.key, "title": s.title, "status": s.status,
                         "reason": s.reason, "gaps": s.gaps,
                         "elapsed_s": round(result.timings.get(s.key, 0.0), 3)}
                        for s in result.sections]
    prov["gaps"] = result.gaps
    prov["failures"] = [{"path": ctx.rel(p), "message": m} for p, m in campaign.failures]
    prov["tables"] = {name: {"path": p.relative_to(out).as_posix(), "sha256": sha256_file(p)}
                      for name, p in sorted(result.tables.items())}
    try:
        highlights = _highlights(ctx, result)
    except Exception as exc:  # a summary line must never cost the report
        highlights = [f"(summary not available: {type(exc).__name__}: {exc})"]
    prov["highlights"] = result.highlights = highlights
    result.provenance.write_text(jsonio.dumps(prov) + "\n", encoding="utf-8")
    html = render_report(cfg["report"]["title"], result.sections, result.gaps,
                         highlights=highlights,
                         subtitle=f"Campaign: {camp_dir.resolve()} -- {len(campaign.records)} "
                                  f"records, {len(campaign.failures)} file(s) failed to load",
                         float_format=cfg["report"]["float_format"],
                         max_rows=cfg["report"]["max_table_rows"])
    result.html.write_text(html, encoding="utf-8")
    return result


def _highlights(ctx, result) -> list[str]:
    """One line per headline result, from what the sections left in ``ctx.results``."""
    r, out = ctx.results, []
    camp = ctx.campaign
    kinds = camp.index["kind"].value_counts() if len(camp.index) else {}
    out.append(f"{len(camp.records)} records ("
               + ", ".join(f"{int(kinds[k])} {k}" for k in ("actuator", "drilloff", "sieve",
                                                           "ae") if k in kinds)
               + f"); {len(camp.failures)} file(s) failed to load.")
    curves = r.get("drilloff_curves")
    if curves is not None and len(curves):
        for comp, g in curves.groupby("compliance", sort=True):
            out.append(f"Drill-off, {comp}: ROP {g['rop_m_per_h'].min():.3g}-"
                       f"{g['rop_m_per_h'].max():.3g} m/h over WOB {g['wob_kN'].min():.3g}-"
                       f"{g['wob_kN'].max():.3g} kN ({len(g)} steps).")
    damper = r.get("damper_table")
    if damper is not None and len(damper) and "element" in damper:
        for el, g in damper.groupby("element", sort=True):
            out.append(f"Damper, {el}: {len(g)} tests, K {g['stiffness_kN_mm'].min():.3g}-"
                       f"{g['stiffness_kN_mm'].max():.3g} kN/mm, C "
                       f"{g['damping_Ns_mm'].min():.3g}-{g['damping_Ns_mm'].max():.3g} N s/mm; "
                       f"{int(g['nonlinear'].astype(bool).sum())} flagged nonlinear.")
    sieve = r.get("sieve_table")
    if sieve is not None and len(sieve):
        out.append(f"Cuttings: D50 {sieve['d50_um'].min():.3g}-{sieve['d50_um'].max():.3g} um "
                   f"over {len(sieve)} samples.")
    ae = r.get("ae_table")
    if r.get("ae_locations") is not None and ae is not None and \
            not ae["event_rate_per_s"].astype(float).gt(0).any():
        ae = None  # event windows (one event a record): the located events say more
    if ae is not None and len(ae):
        out.append(f"AE: {len(ae)} runs, event rate {ae['event_rate_per_s'].min():.3g}-"
                   f"{ae['event_rate_per_s'].max():.3g} /s"
                   + (f" ({int(ae['event_rate_censored'].astype(bool).sum())} capped: lower "
                      "bounds)" if "event_rate_censored" in ae else "") + ".")
    dem_err = r.get("dem_error")
    if dem_err is not None and len(dem_err):
        top, src = dem_err.iloc[-1], r.get("dem_source") or {}
        origin = "shipped cached sweep" if src.get("shipped") else "given table"
        out.append(f"DEM vs measured ROP ({origin}, {int(top['n'])} steps): RMSE "
                   f"{top['rmse_m_per_h']:.3g} m/h "
                   f"({top['rel_rmse']:.0%} of the mean), bias {top['bias_m_per_h']:+.3g} m/h.")
    laws = r.get("damper_laws")
    if laws is not None and len(laws):
        ch = laws[laws["chosen"].astype(bool)]
        out.append(f"Damper force laws: {len(ch)} records fitted ("
                   + ", ".join(f"{int(n)} {m}" for m, n in ch["law"].value_counts().items())
                   + f"); chosen law NRMSE {ch['nrmse_pct'].min():.2g}-"
                     f"{ch['nrmse_pct'].max():.2g} % of the peak force.")
    ctrl = r.get("damper_control")
    if ctrl is not None and len(ctrl):
        for key, unit in (("current_a", "A"), ("coil_voltage_v", "V")):
            g = ctrl[ctrl[key].notna() & ctrl["yield_force_N"].notna()]
            if len(g) >= 2:
                lo, hi = g.loc[g[key].idxmin()], g.loc[g[key].idxmax()]
                out.append(f"Yield/friction force {lo['yield_force_N']:.3g} N at "
                           f"{lo[key]:.3g} {unit} -> {hi['yield_force_N']:.3g} N at "
                           f"{hi[key]:.3g} {unit} ({len(g)} tests).")
    labv = r.get("sieve_lab_values")
    if labv is not None and len(labv):
        diffs = [abs(v) for c in labv if c.endswith("_diff_pct") for v in labv[c].dropna()]
        if diffs:
            out.append(f"Sieve: d10/d30/d60 of {len(labv)} samples within {max(diffs):.2g} % "
                       "of the lab's own values.")
    locs = r.get("ae_locations")
    if locs is not None and len(locs) and "offset_from_catalogue_mm" in locs:
        out.append(f"AE: {len(locs)} events located {locs['offset_from_catalogue_mm'].min():.3g}"
                   f"-{locs['offset_from_catalogue_mm'].max():.3g} mm from the catalogue "
                   f"location; pick residual RMS {locs['residual_rms_us'].max():.2g} us at most.")
    for line in r.get("loop_findings", []):
        out.append(line)
    return out


def run_demo_report(campaign_dir, out_dir, progress=True) -> ReportResult:
    """The report `bitrock demo` writes for its generated sample campaign (defaults)."""
    return build_report(campaign_dir, out_dir, None, progress)
