"""DEM against the lab, step by step: the cached DEM sweep vs measured drill-off ROP.

Usage::

    python examples/04_dem_vs_lab.py [CAMPAIGN_FOLDER] [OUT_FOLDER] [SWEEP_TABLE]

SWEEP_TABLE is a DEM sweep saved as CSV (the rows of ``bitrock dem sweep``) or its
``--json`` output; without it, the cached sweep shipped with bitrock
(``dem/data/lab_sweep.csv``, computed by ``bitrock dem sweep --config
examples/dem/sweep_lab.toml``) is used. Without a campaign folder, a small
virtual-lab campaign is generated first. The comparison table and figure go to
OUT_FOLDER (default: a new temporary folder). The report's DEM section
(``bitrock report``) does the same, plus the AE and sieve links.
"""
import sys
import tempfile
from pathlib import Path

from labdata.analysis import analyse_drilloff, drilloff_curves
from labdata.campaign import load_campaign
from reports.sections.dem import (compare, dem_ucs_MPa, error_table, load_source,
                                  predictions_from)


def main(argv):
    if argv:
        folder = Path(argv[0])
    else:
        from labdata.virtuallab import generate_campaign
        folder = Path(tempfile.mkdtemp()) / "campaign"
        generate_campaign(folder, seed=0, size="small", kinds=["drilloff"])
    out = Path(argv[1]) if len(argv) > 1 else Path(tempfile.mkdtemp())
    out.mkdir(parents=True, exist_ok=True)

    # 1. The DEM sweep: one row per run (tool, compliance, WOB per cutter, seed, DOC, ...).
    source = load_source(argv[2] if len(argv) > 2 else None)
    if source is None:
        print("the cached DEM sweep dem/data/lab_sweep.csv is not installed: give a sweep "
              "table as the third argument", file=sys.stderr)
        return 1
    print(f"DEM table {source.label}: {len(source.rows)} runs, SHA-256 {source.sha256[:16]}")

    # 2. Mean and sd over seeds per compliance setting and bit WOB (bit WOB = 2 x cutter).
    pred = predictions_from(source, cutters_sharing_wob=2)
    cols = [c for c in ("compliance", "wob_kN", "n_seeds", "doc_m", "doc_sd_m") if c in pred]
    print(pred[cols].to_string(index=False))

    # 3. The measured steps of the campaign's drill-off logs.
    campaign = load_campaign(folder)
    logs = campaign.by_kind("drilloff")
    curves = drilloff_curves([analyse_drilloff(log) for log in logs])

    # 4. DEM DOC -> ROP at each step's rpm (2 cutters per track), scaled from the DEM
    #    rock's UCS to each log's concrete UCS (DOC ~ 1 / UCS at a given force).
    ucs_dem, origin = dem_ucs_MPa(0.0, source.rows)
    strength = {log.meta["run"]: ucs_dem / log.meta["ucs_mpa"] for log in logs
                if log.meta.get("ucs_mpa")}
    print(f"UCS of the DEM rock {ucs_dem:.3g} MPa ({origin})")
    cmp = compare(curves, pred, cutters_per_track=2, strength=strength)
    print(cmp[["compliance", "wob_kN", "measured_rop_m_per_h", "dem_rop_m_per_h",
               "residual_m_per_h"]].to_string(index=False))

    # 5. RMSE and bias per setting (residual = measured - DEM).
    err = error_table(cmp)
    print(err.to_string(index=False))
    cmp.to_csv(out / "dem_vs_measured.csv", index=False)
    print(f"table written to {out / 'dem_vs_measured.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
