"""``bitrock inspect``, ``bitrock synth`` and ``bitrock demo``: the labdata commands.

`inspect_path` and `run_demo` are the functions behind the commands, usable from
Python; the handlers only parse arguments and print.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
import time
from collections import Counter
from pathlib import Path

from . import jsonio
from .errors import BitrockError, InputError

__all__ = ["register", "inspect_path", "inspect_file", "inspect_folder", "record_entry",
           "run_demo", "INSPECT_VERSION"]

INSPECT_VERSION = 1

INSPECT_EPILOG = """\
Exit status: for a folder 0, also when some of its files cannot be read (they are
listed with the reason); for one FILE that cannot be read, 2 (the reason on stderr).
With --strict, 2 when any file failed to load, any record has a QC flag of severity
"error" or a file differs from the campaign's manifest.

Files that do not name their columns (headerless, foreign names, conditions in the
file name, MATLAB variables) are read through a format profile: --format FILE, or
bitrock-format.toml in the data folder or a folder above (see labdata.io.profile).

JSON output (--json; keys sorted, NaN as null, every key always present):
  inspect_version   1 (bumped on any incompatible change)
  path              the PATH argument
  type              "file" or "folder"
  records           list, sorted by path, one object per record:
    kind              "actuator" | "drilloff" | "sieve" | "ae"
    path              file path (relative to PATH for a folder)
    name              record name (run / sample metadata, else the file stem)
    format            file format (csv; ssv, tsv, wsv: ";", tab, blank separated;
                      tdms, lvm, las, xlsx, mat, mat73 (MATLAB v7.3), mseed, ...)
    sha256            SHA-256 of the file
    meta              metadata, canonical keys with units (frequency_hz, wob_kn ...);
                      AE per-trace lists (record_start_ns, record_ids) are left out
    channels          data columns (AE: trace ids)
    units             {channel: unit} of the canonical columns (null outside the
                      nomenclature; AE: "V")
    profile           null, or {path, entry} of the format profile that mapped the file
    rows              number of samples (null for AE)
    traces            number of traces (AE only, else null)
    duration_s        time span of the record [s] (null if unknown)
    sampling_rate_hz  AE sampling rate [Hz] (null for the others)
    qc                list of {code, severity, message, channel, value}
    n_qc_errors, n_qc_warnings   counts of QC flags by severity
  failures          list of {path, message}: files that could not be read and why
                    (message: the loader's reason, with line/channel, without the path)
  manifest          null, or for a virtual-lab campaign folder:
                    {path, seed, size, effects, files, problems: [{path, problem}]}
  summary           {records, failures, by_kind: {kind: n}, qc_errors, qc_warnings,
                     manifest_problems, ok}  (ok: what --strict tests)
"""

SYNTH_EPILOG = """\
The campaign folder holds actuator/, drilloff/, sieve/ and ae/ sub-folders in
the lab's mix of formats (actuator CSV, TDMS, LVM; drill-off CSV with WOB in kg
and LAS; sieve CSV and xlsx; AE MiniSEED with a JSON side-car) and
manifest.json with the seed, effects, software versions and, per file, its
SHA-256, metadata and ground truth. A seed gives byte-identical data files.
"""

def register(subparsers) -> None:
    """Add ``inspect`` and ``synth`` to the ``bitrock`` command line.

    ``bitrock demo`` is registered by `reports.commands` (it adds the report step, and
    nothing in labdata may import reports); it calls `run_demo` and `print_demo_summary`.
    """
    raw = argparse.RawDescriptionHelpFormatter
    p = subparsers.add_parser(
        "inspect", help="list the records of a lab file or folder: kind, metadata, QC",
        description="Load a lab file or every file of a folder and list each record "
                    "(kind, path, metadata, channels, duration, QC flags) and each "
                    "file that could not be read, with the reason.",
        epilog=INSPECT_EPILOG, formatter_class=raw)
    p.add_argument("path", metavar="PATH", help="a lab data file or a campaign folder")
    p.add_argument("--json", action="store_true", help="print the stable JSON document")
    p.add_argument("--strict", action="store_true",
                   help="exit 2 if any file fails, any QC error is raised or the manifest "
                        "does not match")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="print every record's metadata and QC messages (default for a file)")
    p.set_defaults(func=_cmd_inspect)

    p = subparsers.add_parser(
        "synth", help="generate a virtual-lab campaign with known ground truth",
        description="Generate a whole sample campaign (actuator tests, drill-off runs, "
                    "sieve results, AE hits) from the virtual lab's physical models.",
        epilog=SYNTH_EPILOG, formatter_class=raw)
    p.add_argument("out", metavar="OUT", nargs="?", help="output folder (new or empty)")
    p.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    p.add_argument("--effect", metavar="NAME", action="extend", nargs="+", default=[],
                   help="switch an effect on (repeatable; see --list-effects)")
    p.add_argument("--size", choices=("thesis", "small"), default="thesis",
                   help="thesis: the thesis's campaign; small: a few records per kind")
    p.add_argument("--kind", metavar="KIND", action="extend", nargs="+",
                   choices=("actuator", "drilloff", "sieve", "ae"),
                   help="generate only these kinds (default: all; a kind's files do not "
                        "depend on the others)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an earlier virtual-lab campaign in OUT")
    p.add_argument("--list-effects", action="store_true",
                   help="list the effects and exit")
    p.add_argument("--json", action="store_true",
                   help="print the manifest (or, with --list-effects, the effects) as JSON")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="processes, one kind each (default: one per kind up to the CPUs; "
                        "the files do not depend on it)")
    p.add_argument("--quiet", action="store_true", help="no progress messages")
    p.set_defaults(func=_cmd_synth)


# ----------------------------------------------------------------------------- inspect

def _io_module(name):
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name == name:
            raise BitrockError(f"{name} is missing: cannot load lab files") from None
        raise


# AE metadata with one entry per trace: data rather than metadata, left out of the summary.
_PER_TRACE_KEYS = ("record_start_ns", "record_ids")


def record_entry(record, root: Path | None = None) -> dict:
    """The stable JSON object of one record (see ``bitrock inspect --help``)."""
    s = record.summary()
    path = _rel(record.source, root)
    qc = [f.to_dict() for f in record.qc]
    is_ae = record.kind == "ae"
    return {
        "kind": record.kind, "path": path, "name": record.name,
        "format": s.get("format"), "sha256": s.get("sha256"),
        "meta": jsonio.to_jsonable({k: v for k, v in record.meta.items()
                                    if k not in _PER_TRACE_KEYS}),
        "channels": [str(c) for c in s.get("channels", [])],
        "units": _units(record, s),
        "profile": _profile_of(record),
        "rows": None if is_ae else s.get("rows"),
        "traces": s.get("traces") if is_ae else None,
        "duration_s": s.get("duration_s"),
        "sampling_rate_hz": s.get("sampling_rate_hz") if is_ae else None,
        "qc": qc,
        "n_qc_errors": sum(f["severity"] == "error" for f in qc),
        "n_qc_warnings": sum(f["severity"] == "warning" for f in qc),
    }


def _units(record, summary) -> dict:
    """Unit of each channel: from the canonical name (labdata.nomenclature); AE: volts."""
    if record.kind == "ae":
        return {str(c): "V" for c in summary.get("channels", [])}
    from .io.naming import parse_name
    out = {}
    for c in summary.get("channels", []):
        q, u = parse_name(str(c))
        out[str(c)] = None if q is None else q.unit
    return out


def _profile_of(record):
    prof = record.provenance.get("profile")
    if not isinstance(prof, dict):
        return None
    return {"path": prof.get("path"), "entry": prof.get("entry")}


def _document(path, kind, records, failures, manifest, root=None) -> dict:
    entries = sorted((record_entry(r, root) for r in records), key=lambda e: e["path"])
    fails = sorted(({"path": _rel(p, root), "message": _reason(p, m)} for p, m in failures),
                   key=lambda f: f["path"])
    n_err = sum(e["n_qc_errors"] for e in entries)
    n_problems = len(manifest["problems"]) if manifest else 0
    summary = {"records": len(entries), "failures": len(fails),
               "by_kind": dict(sorted(Counter(e["kind"] for e in entries).items())),
               "qc_errors": n_err, "qc_warnings": sum(e["n_qc_warnings"] for e in entries),
               "manifest_problems": n_problems,
               "ok": not fails and not n_err and not n_problems}
    return {"inspect_version": INSPECT_VERSION, "path": str(path), "type": kind,
            "records": entries, "failures": fails, "manifest": manifest, "summary": summary}


def _reason(path, message) -> str:
    """The message without the leading file path (the document gives the path)."""
    message, path = str(message), str(path)
    if path and message.startswith(path):
        rest = message[len(path):].lstrip(":, ")
        return rest or message
    return message


def _rel(p, root) -> str:
    if root is None:
        return str(p)
    try:
        return Path(p).resolve().relative_to(root.resolve()).as_posix()
    except ValueError:
        return str(p)


def inspect_file(path) -> dict:
    """Inspect one file; a file that cannot be read is listed under ``failures``."""
    io = _io_module("labdata.io")
    records, failures = [], []
    try:
        records.append(io.load(path))
    except BitrockError as exc:
        failures.append((str(path), str(exc)))
    except (OSError, UnicodeDecodeError) as exc:
        failures.append((str(path), f"{type(exc).__name__}: {exc}"))
    return _document(path, "file", records, failures, None)


def inspect_folder(path):
    """Inspect every file of a folder; returns ``(document, Campaign)``."""
    from .virtuallab.campaign import MANIFEST_NAME, read_manifest, verify_manifest
    campaign_mod = _io_module("labdata.campaign")
    root = Path(path)
    campaign = campaign_mod.load_campaign(root, strict=False)
    manifest = None
    if (root / MANIFEST_NAME).is_file():
        try:
            m = read_manifest(root)
            problems = [{"path": p, "problem": why} for p, why in verify_manifest(root)]
            manifest = {"path": MANIFEST_NAME, "seed": m.get("seed"), "size": m.get("size"),
                        "effects": m.get("effects", []), "files": len(m.get("files", [])),
                        "problems": problems}
        except BitrockError as exc:
            manifest = {"path": MANIFEST_NAME, "seed": None, "size": None, "effects": [],
                        "files": 0, "problems": [{"path": MANIFEST_NAME, "problem": str(exc)}]}
    doc = _document(path, "folder", campaign.records, campaign.failures, manifest, root)
    return doc, campaign


def inspect_path(path) -> dict:
    """The ``bitrock inspect --json`` document of a file or folder.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(2, "no such file or folder", str(p))
    return inspect_folder(p)[0] if p.is_dir() else inspect_file(p)


def _key_meta(e) -> str:
    m = e["meta"]

    def num(key, unit, fmt="{:g}"):
        v = m.get(key)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return fmt.format(v) + f" {unit}"
        return None

    if e["kind"] == "actuator":
        n = m.get("rings")
        rings = None if n is None else f"{n} ring" + ("" if n == 1 else "s")
        parts = [m.get("element"), rings, num("frequency_hz", "Hz"), num("amplitude_mm", "mm"),
                 num("preload_kn", "kN")]
    elif e["kind"] == "drilloff":
        parts = [m.get("compliance"), num("bit_diameter_mm", "mm"), num("ucs_mpa", "MPa")]
    elif e["kind"] == "sieve":
        parts = [m.get("compliance"), num("wob_kn", "kN", "{:.3g}"), num("dry_mass_g", "g dry")]
    else:
        parts = [num("gain_db", "dB"), num("trigger_v", "V trigger")]
    return ", ".join(str(p) for p in parts if p not in (None, ""))


def _qc_cell(e) -> str:
    if not e["qc"]:
        return "ok"
    codes = sorted({f["code"] for f in e["qc"] if f["severity"] != "info"})
    counts = f"{e['n_qc_errors']}E {e['n_qc_warnings']}W"
    return counts + (": " + ",".join(codes) if codes else "")


def _table(rows, header) -> str:
    widths = [max(len(str(r[i])) for r in [header] + rows) for i in range(len(header))]
    lines = ["  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip()
             for r in [header] + rows]
    return "\n".join(lines)


def format_inspection(doc, verbose=False) -> str:
    """Readable text of an inspection document (what ``bitrock inspect`` prints)."""
    s = doc["summary"]
    kinds = ", ".join(f"{n} {k}" for k, n in s["by_kind"].items()) or "none"
    out = [f"{doc['path']}: {s['records']} record(s) ({kinds}), {s['failures']} failure(s), "
           f"QC: {s['qc_errors']} error(s), {s['qc_warnings']} warning(s)"]
    if doc["records"]:
        rows = []
        for e in doc["records"]:
            size = f"{e['traces']} traces" if e["kind"] == "ae" else f"{e['rows']} rows"
            dur = "" if e["duration_s"] is None else f"{e['duration_s']:.4g}"
            rows.append([e["kind"], e["name"], e["format"] or "", _key_meta(e), size,
                         len(e["channels"]), dur, _qc_cell(e), e["path"]])
        out += ["", _table(rows, ["KIND", "NAME", "FORMAT", "METADATA", "SIZE", "CHANNELS",
                                  "DURATION_S", "QC", "PATH"])]
    if verbose:
        for e in doc["records"]:
            out += ["", f"{e['path']} ({e['kind']}, {e['format']}):"]
            out += [f"  {k}: {v}" for k, v in sorted(e["meta"].items())]
            out.append("  channels: " + ", ".join(e["channels"]))
            if e["kind"] != "ae":
                out.append("  units: " + ", ".join(f"{c} [{u}]" for c, u in e["units"].items()
                                                   if u is not None))
            if e["profile"]:
                out.append(f"  format profile: {e['profile']['path']}, "
                           f"{e['profile']['entry']}")
            out += [f"  QC {f['severity']}: {f['code']}"
                    + (f" [{f['channel']}]" if f["channel"] else "") + f": {f['message']}"
                    for f in e["qc"]]
    if doc["failures"]:
        out += ["", f"FAILURES ({len(doc['failures'])}):"]
        out += [f"  {f['path']}: {f['message']}" for f in doc["failures"]]
    m = doc.get("manifest")
    if m:
        state = ("all files match" if not m["problems"]
                 else f"{len(m['problems'])} problem(s)")
        out += ["", f"manifest: virtual-lab campaign, seed {m['seed']}, size {m['size']}, "
                    f"effects {', '.join(m['effects']) or 'none'}; {m['files']} record file(s), "
                    f"{state}"]
        out += [f"  {p['path']}: {p['problem']}" for p in m["problems"]]
    return "\n".join(out)


def _emit(text: str) -> None:
    """Print to stdout; a reader that stops early (``| head``) is not an error."""
    try:
        print(text, flush=True)
    except BrokenPipeError:
        # Point stdout at devnull so that the interpreter's final flush does not fail too.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


def _progress(command):
    def say(msg):
        print(f"bitrock {command}: {msg}", file=sys.stderr, flush=True)
    return say


def _cmd_inspect(args) -> int:
    doc = inspect_path(args.path)
    if args.json:
        _emit(jsonio.dumps(doc))
    else:
        _emit(format_inspection(doc, verbose=args.verbose or doc["type"] == "file"))
    if doc["type"] == "file" and doc["failures"]:
        f = doc["failures"][0]
        print(f"bitrock inspect: error: {f['path']}: {f['message']}", file=sys.stderr)
        return 2
    if args.strict and not doc["summary"]["ok"]:
        s = doc["summary"]
        print(f"bitrock inspect: strict: {s['failures']} failure(s), {s['qc_errors']} QC "
              f"error(s), {s['manifest_problems']} manifest problem(s)", file=sys.stderr)
        return 2
    return 0


# ----------------------------------------------------------------------------- synth

def _cmd_synth(args) -> int:
    from .virtuallab import available_effects, generate_campaign
    if args.list_effects:
        effects = available_effects()
        if args.json:
            _emit(jsonio.dumps([e.to_dict() for e in effects.values()]))
        else:
            rows = [[e.name, "/".join(e.kinds), e.description] for e in effects.values()]
            _emit(_table(rows, ["EFFECT", "KIND", "DESCRIPTION"]) if rows else "no effects")
        return 0
    if not args.out:
        raise InputError("synth: OUT (the output folder) is required unless --list-effects")
    t0 = time.perf_counter()
    manifest = generate_campaign(args.out, seed=args.seed, effects=args.effect, size=args.size,
                                 kinds=args.kind, overwrite=args.overwrite, jobs=args.jobs,
                                 progress=None if args.quiet else _progress("synth"))
    elapsed = time.perf_counter() - t0
    if args.json:
        _emit(jsonio.dumps(manifest))
    else:
        counts = ", ".join(f"{n} {k}" for k, n in manifest["counts"].items())
        print(f"wrote {len(manifest['files'])} records ({counts}) to {args.out} in "
              f"{elapsed:.1f} s; seed {manifest['seed']}, size {manifest['size']}, effects "
              f"{', '.join(manifest['effects']) or 'none'}; ground truth in "
              f"{Path(args.out) / 'manifest.json'}")
    return 0


# ----------------------------------------------------------------------------- demo

def run_demo(out, seed=0, progress=True, size="thesis", effects=()) -> dict:
    """Generate the sample campaign into ``out/campaign``, inspect it, write the inventory.

    Steps (each later issue adds its own after these): generate (virtual lab), inspect
    (campaign loader + manifest check), inventory (``inventory.csv``, ``inventory.json``).

    Parameters
    ----------
    out : str or path-like
        Output folder (created); an earlier demo's ``campaign`` in it is replaced.
    seed : int
        Virtual-lab seed. [-]
    progress : bool
        Print one line per step on stderr.
    size : {"thesis", "small"}
        Campaign size.
    effects : iterable of str
        Virtual-lab effects of the sample campaign (``bitrock synth --list-effects``);
        recorded in the manifest as the ground truth.

    Returns
    -------
    dict
        ``out``, ``campaign_dir``, ``manifest`` (the virtual lab's), ``campaign`` (the
        loaded `Campaign`), ``inspection`` (the inspect document), ``inventory_csv``,
        ``inventory_json`` (paths) and ``timings_s`` (per step). [s]
    """
    from .virtuallab import generate_campaign
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder")
    say = _progress("demo") if progress else (lambda msg: None)
    timings = {}
    camp_dir = out / "campaign"
    out.mkdir(parents=True, exist_ok=True)

    t0 = time.perf_counter()
    effects = tuple(effects)
    say(f"[1/3] generating the {size} sample campaign (seed {seed}, effects "
        f"{', '.join(effects) or 'none'}) into {camp_dir}")
    manifest = generate_campaign(camp_dir, seed=seed, effects=effects, size=size,
                                 overwrite=True)
    timings["generate"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    say(f"[2/3] inspecting {camp_dir}")
    doc, campaign = inspect_folder(camp_dir)
    timings["inspect"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    say("[3/3] writing the inventory")
    inv_csv, inv_json = out / "inventory.csv", out / "inventory.json"
    _inventory_table(campaign, doc).to_csv(inv_csv, index=False)
    inv_json.write_text(jsonio.dumps(doc) + "\n", encoding="utf-8")
    timings["inventory"] = time.perf_counter() - t0
    return {"out": str(out), "campaign_dir": str(camp_dir), "manifest": manifest,
            "campaign": campaign, "inspection": doc, "inventory_csv": str(inv_csv),
            "inventory_json": str(inv_json), "timings_s": timings}


def _inventory_table(campaign, doc):
    """The campaign loader's index, sorted by path (built from the document if absent)."""
    import pandas as pd
    index = getattr(campaign, "index", None)
    if isinstance(index, pd.DataFrame) and len(index) == len(doc["records"]):
        return index.sort_values("path", kind="stable") if "path" in index else index
    rows = [{"kind": e["kind"], "path": e["path"], "name": e["name"], "format": e["format"],
             "n_qc_warnings": e["n_qc_warnings"], "n_qc_errors": e["n_qc_errors"],
             "qc_codes": ";".join(sorted({f["code"] for f in e["qc"]}))}
            for e in doc["records"]]
    return pd.DataFrame(rows)


def print_demo_summary(result) -> None:
    """Print what `run_demo` generated and inspected (stdout)."""
    doc, m = result["inspection"], result["manifest"]
    s = doc["summary"]
    kinds = ", ".join(f"{n} {k}" for k, n in s["by_kind"].items())
    t = result["timings_s"]
    print(f"generated the {m['size']} sample campaign (seed {m['seed']}): "
          f"{len(m['files'])} records in {t['generate']:.1f} s -> {result['campaign_dir']}")
    print(f"inspected in {t['inspect']:.1f} s: {s['records']} records ({kinds}), "
          f"{s['failures']} failure(s), QC: {s['qc_errors']} error(s), "
          f"{s['qc_warnings']} warning(s), manifest problems: {s['manifest_problems']}")
    print(f"inventory: {result['inventory_csv']}, {result['inventory_json']}")
