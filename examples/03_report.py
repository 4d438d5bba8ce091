"""The whole report from Python: configure, build, read the result.

Usage::

    python examples/03_report.py [CAMPAIGN_FOLDER] [OUT_FOLDER]

Without a campaign folder, a small virtual-lab campaign is generated first; the
report goes to OUT_FOLDER (default: a temporary folder). The command-line
equivalent is ``bitrock report CAMPAIGN OUT [--config FILE]``.
"""
import sys
import tempfile
from pathlib import Path

import pandas as pd

from reports.report import build_report


def main(argv):
    if argv:
        folder = Path(argv[0])
    else:
        from labdata.virtuallab import generate_campaign
        folder = Path(tempfile.mkdtemp()) / "campaign"
        generate_campaign(folder, seed=0, size="small", kinds=["drilloff", "sieve"])
    out = Path(argv[1]) if len(argv) > 1 else Path(tempfile.mkdtemp()) / "report"

    # 1. A configuration as a dict (the same keys as a TOML file; see reports.config).
    config = {"report": {"title": "Drill-off and cuttings",
                         "sections": ["inventory", "drilloff", "cuttings", "provenance"],
                         "figure_formats": ["png"]},
              "drilloff": {"confidence": 0.9, "max_log_figures": 1}}

    # 2. Build it: every section the data allows; gaps are listed, not fatal.
    result = build_report(folder, out, config, progress=False)
    print(f"report: {result.html}")
    for section in result.sections:
        print(f"  {section.key:<10} {section.status}")
    for gap in result.gaps:
        print(f"  not available: {gap}")

    # 3. The tables are plain CSV files, ready for pandas.
    steps = pd.read_csv(result.tables["drilloff_steps"])
    print(steps[["compliance", "wob_kN", "rop_m_per_h", "rop_ci_low_m_per_h",
                 "rop_ci_high_m_per_h"]].to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
