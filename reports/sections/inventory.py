"""Inventory and QC: every record of the campaign, its QC flags, and the files that failed."""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from .content import Section

TITLE = "Inventory and quality control"

_INDEX_SHOWN = ["kind", "file", "name", "format", "rows", "duration_s", "run", "compliance",
                "element", "n_qc_info", "n_qc_warnings", "n_qc_errors", "qc_codes", "ok"]


def build(ctx) -> Section:
    camp = ctx.campaign
    s = Section("inventory", TITLE)
    idx = camp.index.copy()
    if "path" in idx:
        idx["path"] = [ctx.rel(p) for p in idx["path"]]
    kinds = ("actuator", "drilloff", "sieve", "ae")
    counts = pd.DataFrame({
        "kind": list(kinds),
        "records": [int((idx["kind"] == k).sum()) for k in kinds],
        "with_qc_warnings": [int(((idx["kind"] == k) & (idx["n_qc_warnings"] > 0)).sum())
                             for k in kinds],
        "with_qc_errors": [int(((idx["kind"] == k) & (idx["n_qc_errors"] > 0)).sum())
                           for k in kinds]})
    s.text(f"{len(camp.records)} records loaded from {ctx.campaign_dir}; "
           f"{len(camp.failures)} file(s) could not be read; "
           f"{len(camp.skipped)} file(s) are not records (side-cars, manifest, other files).")
    s.table("inventory_counts", counts, "Records per kind")

    fails = pd.DataFrame([{"file": ctx.rel(p), "reason": ctx.rel_text(m)}
                          for p, m in camp.failures], columns=["file", "reason"])
    if len(fails):
        s.text(f"{len(fails)} file(s) failed to load; they are left out of every analysis "
               "below:", "warn")
    else:
        s.text("Every candidate file loaded.")
    s.table("failed_files", fails, "Files that failed to load, and why")

    s.table("inventory", idx, "One row per record (QC counts and codes from labdata.qc)",
            html_columns=_INDEX_SHOWN)

    flags = [{"file": ctx.rel(r.source), "kind": r.kind, "code": f.code,
              "severity": f.severity, "channel": f.channel, "value": f.value,
              "message": ctx.rel_text(f.message)} for r in camp.records for f in r.qc]
    flags = pd.DataFrame(flags, columns=["file", "kind", "code", "severity", "channel", "value",
                                         "message"])
    s.table("qc_flags", flags, "Every QC flag raised on the records")

    skipped = pd.DataFrame({"file": [ctx.rel(p) for p in camp.skipped]})
    s.table("skipped_files", skipped, "Files that are not lab records (not loaded)")

    _manifest(ctx, s)
    return s


def _manifest(ctx, s):
    """A virtual-lab campaign carries a manifest: check the files against it."""
    if not (Path(ctx.campaign_dir) / "manifest.json").is_file():
        return
    from labdata.virtuallab import read_manifest, verify_manifest
    try:
        man = read_manifest(ctx.campaign_dir)
        problems = verify_manifest(ctx.campaign_dir)
    except Exception as exc:  # a broken manifest is reported, it does not stop the report
        s.text(f"manifest.json could not be read: {exc}", "warn")
        return
    ctx.results["manifest"] = man
    s.text(f"Virtual-lab campaign: seed {man.get('seed')}, size {man.get('size')!s}, "
           f"effects: {', '.join(man.get('effects') or []) or 'none'}.", "note")
    tab = pd.DataFrame(problems, columns=["file", "problem"])
    s.text(f"{len(tab)} file(s) differ from the manifest." if len(tab) else
           "Every file listed in manifest.json matches its SHA-256.")
    if len(tab):
        s.table("manifest_problems", tab, "Files that differ from manifest.json")
