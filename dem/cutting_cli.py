"""``bitrock dem cut`` and ``bitrock dem sweep``: cutting runs from TOML configs.

The coordinator calls `register_cutting(dem_subparsers)` from `dem.cli`.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from .errors import DemError

__all__ = ["register_cutting"]


def _json_safe(obj):
    # dem imports no sibling package: labdata.jsonio's rules (NaN -> null) by hand
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _read(path):
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DemError(f"{path}: config file not found") from None
    except UnicodeDecodeError as e:
        raise DemError(f"{path}: not UTF-8 text ({e})") from None


def _read_damper(path, config_path):
    """The parsed ``bitrock damper analyze --json`` document at `path` (relative to the
    config file's folder) and the resolved path."""
    p = Path(path)
    if not p.is_absolute():
        p = Path(config_path).parent / p
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DemError(f"{config_path}: [tool] damper_json={path!r}: {p} not found") from None
    except UnicodeDecodeError as e:
        raise DemError(f"{p}: not UTF-8 text ({e})") from None
    try:
        return json.loads(text), p
    except json.JSONDecodeError as e:
        raise DemError(f"{p}: not valid JSON: {e.msg} (line {e.lineno}, column {e.colno})") \
            from None


def _resolve_tool(tool, config_path):
    """A ``[tool]`` table with K and C from its damper_json, if it has one."""
    from .cutting.config import apply_damper
    if not tool or not tool.get("damper_json") or tool["kind"] == "rigid":
        return tool
    doc, p = _read_damper(tool["damper_json"], config_path)
    return apply_damper({"tool": tool}, doc, source=str(p))["tool"]


def register_cutting(dem_subparsers) -> None:
    """Add ``cut`` and ``sweep`` to the ``dem`` sub-command parsers."""
    c = dem_subparsers.add_parser(
        "cut", help="one single-cutter DEM run from a TOML config",
        description=_cut.__doc__)
    c.add_argument("--config", required=True, help="RUN.toml (see dem.cutting.config)")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=_cut)
    s = dem_subparsers.add_parser(
        "sweep", help="WOB x BHP x tool sweep of cutting runs (parallel, resumable)",
        description=_sweep.__doc__)
    s.add_argument("--config", required=True, help="SWEEP.toml (see dem.cutting.config)")
    s.add_argument("--cache", default=None, help="cache folder (default: next to the config)")
    s.add_argument("--workers", type=int, default=None, help="local processes (default: cores)")
    s.add_argument("--scheduler", default=None, help="dask.distributed scheduler address")
    s.add_argument("--json", action="store_true", help="print the results as JSON rows")
    s.add_argument("--out", default=None, help="also write the results table to this CSV")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.set_defaults(func=_sweep)


def _cut(args) -> int:
    """Run one cut and print its summary.

    JSON fields (--json): the per-run row of `dem.cutting.outputs.summarize`
    (``tool, wob_N, pressure_Pa, doc_max_m, doc_mean_m, fs_mean_N, fn_mean_N,
    fn_over_fs, specific_energy_Pa, removed_area_path_m2,
    removed_area_deleted_m2, mrr_m3_s, mse_thesis_Pa, mse_energy_Pa,
    rop_m_per_h, vibration_amplitude_m, vibration_frequency_hz,
    crack_events_per_m, crack_energy_J_per_m, fragments, ...``) plus
    ``config`` (the resolved configuration).
    """
    from .cutting.build import build_run
    from .cutting.config import parse_run_config
    from .cutting.outputs import summarize
    from .cutting.sweep import run_labels
    cfg = parse_run_config(_read(args.config), source=str(args.config))
    cfg["tool"] = _resolve_tool(cfg["tool"], args.config)
    run, distance, mat = build_run(cfg)
    res = run.run(distance)
    layout = cfg["tool"]["layout"] if cfg["tool"] else "lab"
    row = summarize(res, rpm=cfg["output"]["rpm"], layout=layout, porosity=mat.porosity)
    row.update(run_labels(cfg, run))
    if args.json:
        print(json.dumps(_json_safe({**row, "config": cfg}), sort_keys=True))
    else:
        for k, v in row.items():
            print(f"{k:28s} {v:.6g}" if isinstance(v, float) else f"{k:28s} {v}")
    return 0


def _sweep(args) -> int:
    """Run a sweep (default: the field matrix 6 WOB x 5 BHP x 2 tools) in parallel.

    Finished runs are cached as JSON under the cache folder by a hash of their
    inputs, so an interrupted sweep resumes. JSON (--json): a list of rows as
    for ``dem cut`` plus ``key`` (the input hash) and ``seed``.
    """
    from .cutting.config import parse_sweep_config
    from .cutting.sweep import run_sweep
    if args.workers is not None and args.workers < 1:
        raise DemError(f"--workers {args.workers}: must be >= 1")
    sw = parse_sweep_config(_read(args.config), source=str(args.config))
    sw["tool_configs"] = {k: _resolve_tool(t, args.config) for k, t in sw["tool_configs"].items()}
    cache = Path(args.cache) if args.cache else Path(args.config).with_suffix(".cache")
    table = run_sweep(sw, cache, workers=args.workers, scheduler=args.scheduler,
                      progress=not args.no_progress)
    if args.out:
        table.to_csv(args.out, index=False)
    if args.json:
        print(json.dumps(_json_safe(table.to_dict(orient="records")), sort_keys=True))
    else:
        cols = [c for c in ("compliance", "bit_wob_kN", "wob_N", "pressure_Pa", "seed",
                            "doc_mean_m", "mse_thesis_Pa",
                            "mrr_m3_s", "rop_m_per_h") if c in table.columns]
        print(table[cols].to_string(index=False))
    failed = table.attrs.get("failed", [])
    if failed:
        # the finished runs are cached and in the table (and --out); the failures are
        # named one per line, and the exit status says the sweep is incomplete
        raise DemError(f"{len(failed)} of {len(table)} runs failed (the others are cached "
                       "and listed above):\n  " + "\n  ".join(failed))
    return 0
