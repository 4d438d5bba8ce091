"""The virtual lab: whole sample campaigns generated from declared physical models.

Each record kind has its own generator module, written against one interface:

- `labdata.virtuallab.actuator` -- actuator (damper) tests over the thesis test matrix;
- `labdata.virtuallab.drilloff` -- the lab drill-off runs (and the run plan);
- `labdata.virtuallab.cuttings` -- sieve results of the runs' cuttings;
- `labdata.virtuallab.ae` -- triggered acoustic-emission hits of the runs.

This package orchestrates them: `generate_campaign` builds the run plan, gives
every generator its own random stream (`labdata.virtuallab.rng`), writes the
records through the `labdata.io` writers in the formats a real lab would leave
behind and writes ``manifest.json`` with the ground truth. Effects (a
nonlinearity, a rig effect ...) are switched on by name; `available_effects`
lists them (`labdata.virtuallab.effects`).

The generator modules are imported only when a campaign is generated, so this
package imports fast and a missing generator fails with a message naming it.
"""
from __future__ import annotations

from .campaign import MANIFEST_NAME, SIZES, generate_campaign, read_manifest, verify_manifest
from .effects import Effect, GeneratorMissingError, available_effects, resolve_effects
from .rng import STREAMS, spawn_streams

__all__ = ["generate_campaign", "read_manifest", "verify_manifest", "MANIFEST_NAME", "SIZES",
           "Effect", "GeneratorMissingError", "available_effects", "resolve_effects",
           "STREAMS", "spawn_streams"]
