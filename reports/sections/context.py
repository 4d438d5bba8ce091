"""What every section builder receives: the campaign, the configuration and shared results."""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["ReportContext"]


@dataclass
class ReportContext:
    """State shared by the section builders of one report.

    Attributes
    ----------
    campaign : labdata.campaign.Campaign
        The loaded campaign.
    config : dict
        Checked configuration (`reports.config`).
    campaign_dir, out_dir : pathlib.Path
    progress : bool
        Show progress bars (only on a terminal).
    results : dict
        Results one section leaves for a later one (``drilloff_curves`` for the AE and
        DEM sections, ...).
    """

    campaign: object
    config: dict
    campaign_dir: Path
    out_dir: Path
    progress: bool = True
    results: dict = field(default_factory=dict)

    def rel(self, path) -> str:
        """A campaign file as a path relative to the campaign folder (POSIX), for tables
        that must not depend on where the campaign lies."""
        try:
            return Path(path).resolve().relative_to(self.campaign_dir.resolve()).as_posix()
        except (ValueError, OSError, TypeError):
            return str(path)

    def rel_text(self, text) -> str:
        """A message with the campaign folder's path taken out of the file names in it."""
        text = str(text)
        for root in {str(self.campaign_dir), str(self.campaign_dir.resolve())}:
            text = text.replace(root.rstrip("/") + "/", "")
        return text

    def iterate(self, items, desc: str):
        """``items`` with a progress bar on stderr when showing progress on a terminal."""
        items = list(items)
        if not self.progress or not sys.stderr.isatty() or len(items) < 2:
            return items
        from tqdm import tqdm
        return tqdm(items, desc=desc, file=sys.stderr, leave=False)
