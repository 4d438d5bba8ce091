"""Drill-off analysis step by step: ROP per WOB step, drill-off curves, MSE.

Usage::

    python examples/01_drilloff.py [CAMPAIGN_FOLDER] [OUT_FOLDER]

Without a campaign folder, a small virtual-lab campaign is generated into a
temporary folder first (seed 0). Figures go to OUT_FOLDER (default: a new
temporary folder).
"""
import sys
import tempfile
from pathlib import Path

from labdata.analysis import analyse_drilloff, drilloff_curves
from labdata.analysis.figures import depth_time_figure, drilloff_curve_figure
from labdata.campaign import load_campaign


def main(argv):
    if argv:
        folder = Path(argv[0])
    else:
        from labdata.virtuallab import generate_campaign
        folder = Path(tempfile.mkdtemp()) / "campaign"
        generate_campaign(folder, seed=0, size="small", kinds=["drilloff"])
    out = Path(argv[1]) if len(argv) > 1 else Path(tempfile.mkdtemp())
    out.mkdir(parents=True, exist_ok=True)

    # 1. Load every file of the folder; files that fail are listed, not fatal.
    campaign = load_campaign(folder)
    print(f"{len(campaign.by_kind('drilloff'))} drill-off logs; "
          f"{len(campaign.failures)} file(s) failed")

    # 2. Analyse each log: constant-WOB steps, ROP with its interval, normalised ROP, MSE.
    results = []
    for log in campaign.by_kind("drilloff"):
        res = analyse_drilloff(log)
        print(res.summary())
        results.append(res)

    # 3. All steps of all logs: the drill-off curves per compliance setting.
    curves = drilloff_curves(results)
    print(curves[["compliance", "wob_kN", "rop_m_per_h", "rop_ci_low_m_per_h",
                  "rop_ci_high_m_per_h", "mse_MPa"]].to_string(index=False))

    # 4. Figures (matplotlib Figure objects: save them anywhere).
    depth_time_figure(campaign.by_kind("drilloff")[0], results[0]).savefig(
        out / "drilloff_depth_time.png", dpi=80)
    drilloff_curve_figure(curves).savefig(out / "drilloff_curves.png", dpi=80)
    print(f"figures written to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
