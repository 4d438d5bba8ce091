"""Provenance: versions, configuration, seeds, the hash of every input file, the command."""
from __future__ import annotations

import pandas as pd

from .content import Section

TITLE = "Provenance"


def _flatten(cfg):
    for table, values in cfg.items():
        for key, value in values.items():
            yield {"table": table, "key": key,
                   "value": ", ".join(value) if isinstance(value, list) else str(value)}


def build(ctx) -> Section:
    prov = ctx.results["provenance"]
    s = Section("provenance", TITLE)
    s.text("To regenerate this report exactly: the same command and configuration on input "
           "files with the SHA-256 below, with the package versions below. The full record "
           "is in provenance.json.")
    s.text(f"Command line: {prov['command_line']}")
    s.text(f"Written {prov['created_utc']} on {prov['platform']}.", "note")
    if prov.get("config_file"):
        s.text(f"Configuration file {prov['config_file']['path']} "
               f"(SHA-256 {prov['config_file']['sha256']}).")
    else:
        s.text("Configuration: the defaults (no --config file).")
    dem = prov.get("dem_table")
    if dem:
        origin = ("shipped cached sweep" if dem.get("shipped")
                  else "given with [dem] predictions")
        s.text(f"DEM table: {dem['path']} ({origin}, {dem['bytes']} bytes, "
               f"SHA-256 {dem['sha256']}).")
    s.table("provenance_versions", pd.DataFrame(
        [{"package": k, "version": v} for k, v in prov["versions"].items()]),
        "Software versions")
    s.table("provenance_config", pd.DataFrame(list(_flatten(prov["config"]))),
            "Configuration used (defaults filled in)")
    seeds = prov.get("seeds")
    if seeds:
        s.text(f"Virtual-lab campaign seed {seeds['campaign_seed']} (size {seeds['size']}, "
               f"effects: {', '.join(seeds.get('effects') or []) or 'none'}; random streams "
               f"{', '.join(seeds.get('streams') or [])} spawned from it).")
    else:
        s.text("No manifest.json: a measured campaign, no generator seed.", "note")
    s.table("provenance_inputs", pd.DataFrame(prov["inputs"], columns=["path", "bytes",
                                                                       "sha256"]),
            "SHA-256 of every file in the campaign folder")
    return s
