"""The report's sections, one module each, built in this order.

Each module has ``TITLE`` and ``build(ctx) -> Section`` (`reports.sections.content`);
``ctx`` is a `reports.sections.context.ReportContext`. A section whose analysis
package is missing, or whose data the campaign lacks, returns a section that says
"not available" and why, rather than failing the report.
"""
from __future__ import annotations

import importlib

__all__ = ["SECTION_MODULES", "section_module", "section_title"]

# key -> module (order = display order = build order: later sections use earlier results)
SECTION_MODULES = {
    "inventory": "reports.sections.inventory",
    "damper": "reports.sections.damper",
    "drilloff": "reports.sections.drilloff",
    "cuttings": "reports.sections.cuttings",
    "acoustic": "reports.sections.acoustic",
    "dem": "reports.sections.dem",
    "validation": "reports.sections.validation",
    "provenance": "reports.sections.provenance",
}


def section_module(key):
    return importlib.import_module(SECTION_MODULES[key])


def section_title(key) -> str:
    return section_module(key).TITLE
