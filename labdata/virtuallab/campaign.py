"""Generate a whole virtual-lab campaign into a folder, with a ground-truth manifest.

`generate_campaign` runs the four generators (actuator tests, drill-off runs,
sieve results, AE hits), writes every record with the `labdata.io` writers in
the mix of formats a real lab leaves behind, and writes ``manifest.json``: the
seed, the effects, the size, the software versions and, per file, its path,
kind, format, SHA-256, the record's metadata and the generator's ground truth.

Folder layout::

    OUT/manifest.json
    OUT/actuator/NNN_<element>-<rings>r_<f>hz_<a>mm_<p>kn.{csv,tdms,lvm}  (CSV: 1 in 10 in N)
    OUT/drilloff/NN_<run>.{csv,las}       (CSV with WOB as the lab logs it: wob_kg)
    OUT/sieve/NN_<run>.{csv,xlsx}
    OUT/ae/NN_<run>.mseed (+ .mseed.json side-car)

``manifest.json`` (JSON, sorted keys):

- ``manifest_version`` (1), ``generator`` (``labdata.virtuallab``), ``seed``, ``size``,
  ``kinds`` (generated), ``effects`` (names), ``effect_details`` (name -> kinds,
  description), ``streams`` (the spawn order), ``bitrock_version``, ``versions``
  (Python and the packages that shape the files), ``counts`` (kind -> records),
  ``runs`` (the run plan with its model truth);
- ``files``: one entry per record: ``path`` (relative, POSIX), ``kind``, ``format``,
  ``sha256``, ``bytes``, ``name``, ``run``, ``units`` (units written where not the
  canonical ones, else null), ``meta`` (the record's metadata as generated; AE per-trace
  lists are in the side-car), ``truth`` (the generator's ground truth), ``channels``,
  ``rows`` (AE: ``traces``) and, for AE, ``sidecar`` (``path``, ``sha256``, ``bytes``).

Which record gets which format depends only on its position in its kind's
list (never on the random streams), so switching an effect on changes no
file name. For a seed, the data files are byte-identical from run to run;
``manifest.json`` also is, as long as the package versions it records are
the same.
"""
from __future__ import annotations

import copy
import hashlib
import importlib
import io as _stdio
import json
import multiprocessing
import os
import platform
import re
import threading
import zipfile
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Callable

from .. import jsonio
from ..errors import BitrockError, InputError
from ..records import ActuatorRecord, AEHits, DrillOffLog, SieveResult
from .effects import (GENERATORS, available_effects, effects_for, generator_module,
                      resolve_effects)
from .rng import STREAMS, check_seed, spawn_streams

__all__ = ["generate_campaign", "read_manifest", "verify_manifest", "package_versions",
           "MANIFEST_NAME", "MANIFEST_VERSION", "SIZES", "FORMATS"]

MANIFEST_NAME = "manifest.json"
MANIFEST_VERSION = 1
SIZES = ("thesis", "small")

# Units the lab's CSV exports use when they differ from the canonical ones: the drill-off rig
# logs WOB as the suspended mass in kg (kilogram-force); one actuator CSV in ten comes from
# the older DAQ set-up that logged the load cell in newtons.
_DRILLOFF_CSV_UNITS = {"wob": "kg", "depth": "mm"}
_ACTUATOR_OLD_DAQ_UNITS = {"force": "N", "displacement": "mm"}


# Suffix -> format name recorded in the manifest.
FORMATS = {".csv": "csv", ".tdms": "tdms", ".lvm": "lvm", ".las": "las", ".xlsx": "xlsx",
           ".mseed": "mseed"}

# A fixed timestamp for formats that store the writing time (xlsx: zip entries and core
# properties; LVM: header Date/Time), so that a seed gives byte-identical files.
_FIXED_ZIP_TIME = (2000, 1, 1, 0, 0, 0)
_FIXED_ISO_TIME = "2000-01-01T00:00:00Z"

_PACKAGES = ("numpy", "scipy", "pandas", "obspy", "npTDMS", "openpyxl", "lasio")


def _actuator_suffix(i: int) -> str:
    # 80 % CSV, 10 % TDMS, 10 % LVM; positions 1 and 2 so that a small campaign has each.
    return {1: ".tdms", 2: ".lvm"}.get(i % 10, ".csv")


def _actuator_units(i: int, suffix: str):
    return dict(_ACTUATOR_OLD_DAQ_UNITS) if suffix == ".csv" and i % 10 == 5 else None


def _drilloff_suffix(i: int) -> str:
    return ".las" if i % 5 == 1 else ".csv"


def _sieve_suffix(i: int) -> str:
    return ".xlsx" if i % 4 == 1 else ".csv"


def _drilloff_units(i: int, suffix: str):
    return dict(_DRILLOFF_CSV_UNITS) if suffix == ".csv" else None


def _no_units(i: int, suffix: str):
    return None


@dataclass(frozen=True)
class _KindPlan:
    """How one record kind is generated and written."""

    module: str
    record_type: type
    suffix: Callable[[int], str]
    stem: Callable[[int, object], str]
    units: Callable[[int, str], dict | None]
    writer: str
    writer_takes_units: bool

    def generate(self, mod, rng, runs, effects, size):
        if self.module == "actuator":
            return mod.generate_actuator_campaign(rng, effects=effects, size=size)
        fn = {"drilloff": "generate_drilloff_campaign", "cuttings": "generate_sieve_campaign",
              "ae": "generate_ae_campaign"}[self.module]
        # A copy per generator: one that annotates its run dicts cannot touch another's.
        return getattr(mod, fn)(copy.deepcopy(runs), rng, effects=effects)


_PLANS = {
    "actuator": _KindPlan("actuator", ActuatorRecord, _actuator_suffix, lambda i, r:
                          _actuator_stem(i, r), _actuator_units, "write_actuator", True),
    "drilloff": _KindPlan("drilloff", DrillOffLog, _drilloff_suffix, lambda i, r: _run_stem(i, r),
                          _drilloff_units, "write_drilloff", True),
    "sieve": _KindPlan("cuttings", SieveResult, _sieve_suffix, lambda i, r: _run_stem(i, r),
                       _no_units, "write_sieve", False),
    "ae": _KindPlan("ae", AEHits, lambda i: ".mseed", lambda i, r: _run_stem(i, r),
                    _no_units, "write_ae", False),
}


def generate_campaign(out_dir, seed=0, effects=(), size="thesis", *, kinds=None,
                      overwrite=False, jobs=None, progress=None) -> dict:
    """Generate a virtual-lab campaign into ``out_dir`` and return its manifest.

    Parameters
    ----------
    out_dir : str or path-like
        Folder to write; created if missing. It must be empty unless ``overwrite``
        is true and it holds an earlier virtual-lab campaign (its files listed in
        its ``manifest.json`` are removed first; other files are left alone).
    seed : int
        Campaign seed (non-negative); spawns one random stream per generator. [-]
    effects : iterable of str
        Effect names to switch on (see `available_effects`).
    size : {"thesis", "small"}
        ``"thesis"``: the thesis's campaign size; ``"small"``: a few records of each kind.
    kinds : iterable of str, optional
        Generate only these kinds (``actuator``, ``drilloff``, ``sieve``, ``ae``); default
        all. A kind's files are the same whether or not the others are generated.
    overwrite : bool
        Replace an earlier virtual-lab campaign in ``out_dir``.
    jobs : int, optional
        Processes to use, one kind per process (default: one per kind, at most the
        number of CPUs; 1 runs in this process). The files do not depend on it.
    progress : callable, optional
        Called with a short message before each step.

    Returns
    -------
    dict
        The manifest (also written to ``out_dir/manifest.json``); ``files`` holds one
        entry per record: ``path`` (relative, POSIX), ``kind``, ``format``, ``sha256``,
        ``bytes``, ``name``, ``run``, ``units`` (units written, when not the canonical
        ones), ``meta``, ``truth``, ``channels`` (the record's columns as generated; AE:
        trace ids), ``rows`` (AE: ``traces``) and, for AE, ``sidecar`` (``path``,
        ``sha256``, ``bytes``). Per-trace lists of the AE metadata (``record_start_ns``)
        are in the side-car, not repeated in ``meta``.

    Raises
    ------
    InputError
        Bad seed, size, kind or effect name (the message lists the valid ones), an
        effect on a kind not generated, or an output folder that is not empty.
    GeneratorMissingError
        A generator module (or `labdata.io`) is missing; the message names it.

    Notes
    -----
    Random streams: ``numpy.random.SeedSequence(seed).spawn(4)`` in the fixed order
    ``actuator, drilloff, sieve, ae`` (`labdata.virtuallab.rng.STREAMS`); each child
    depends only on the seed and its position, so an effect in one kind leaves the
    other kinds' files byte-identical.
    """
    say = progress or (lambda msg: None)
    seed = check_seed(seed)
    if size not in SIZES:
        raise InputError(f"size: expected one of {', '.join(SIZES)}, got {size!r}")
    kinds = _check_kinds(kinds)
    jobs = _check_jobs(jobs, len(kinds))
    chosen = resolve_effects(effects)
    catalogue = available_effects() if chosen else {}
    idle = sorted(e for e in chosen if not set(catalogue[e].kinds) & set(kinds))
    if idle:
        raise InputError(f"effect {', '.join(map(repr, idle))} changes "
                         f"{'/'.join(catalogue[idle[0]].kinds)} records, which are not "
                         f"generated (kinds: {', '.join(kinds)})")
    _labdata_io()  # fail before writing anything if a writer is missing
    mods = {name: generator_module(name) for name in GENERATORS}
    out = _prepare_out(Path(out_dir), overwrite)
    streams = spawn_streams(seed)

    say(f"planning the {size} campaign (seed {seed})")
    runs = mods["drilloff"].plan_lab_runs(size)
    if jobs == 1:
        files = []
        for kind in kinds:
            say(f"generating and writing {kind} records")
            files += _kind_task(kind, seed, size, sorted(chosen), str(out), runs, streams[kind])
    else:
        # The kinds have independent streams, so each can be generated and written in its own
        # process with exactly the files of a sequential run.
        say(f"generating and writing {', '.join(kinds)} in {jobs} processes")
        with ProcessPoolExecutor(jobs, mp_context=_mp_context()) as pool:
            futures = {kind: pool.submit(_worker, kind, seed, size, sorted(chosen), str(out),
                                         runs) for kind in _by_cost(kinds)}
            results = {kind: f.result() for kind, f in futures.items()}
        files = []
        for kind in kinds:
            status, value = results[kind]
            if status == "error":
                raise _rebuild_error(*value)
            files += value

    from importlib import metadata
    manifest = {
        "manifest_version": MANIFEST_VERSION,
        "generator": "labdata.virtuallab",
        "seed": seed,
        "size": size,
        "kinds": list(kinds),
        "effects": sorted(chosen),
        "effect_details": {name: {"kinds": list(catalogue[name].kinds),
                                  "description": catalogue[name].description}
                           for name in sorted(chosen)},
        "streams": list(STREAMS),
        "bitrock_version": _bitrock_version(metadata),
        "versions": package_versions(),
        "counts": {kind: sum(1 for f in files if f["kind"] == kind) for kind in kinds},
        "runs": jsonio.to_jsonable(runs),
        "files": files,
    }
    (out / MANIFEST_NAME).write_text(jsonio.dumps(manifest) + "\n", encoding="utf-8")
    return json.loads(jsonio.dumps(manifest))


_WRITERS = ("write_actuator", "write_drilloff", "write_sieve", "write_ae")


def _labdata_io():
    from .effects import GeneratorMissingError
    try:
        io = importlib.import_module("labdata.io")
    except ModuleNotFoundError as exc:
        if exc.name == "labdata.io":
            raise GeneratorMissingError(
                "labdata.io is missing: the virtual lab writes its files with its "
                "writers") from None
        raise
    lacking = [w for w in _WRITERS if not callable(getattr(io, w, None))]
    if lacking:
        raise GeneratorMissingError(f"labdata.io lacks {', '.join(lacking)}: the virtual lab "
                                    "writes its files with these writers")
    return io


def _prepare_out(out: Path, overwrite: bool) -> Path:
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()):
        if not overwrite:
            raise InputError(f"{out}: output folder is not empty (choose a new folder, or "
                             "overwrite an earlier virtual-lab campaign with --overwrite)")
        if not (out / MANIFEST_NAME).is_file():
            raise InputError(f"{out}: not empty and holds no {MANIFEST_NAME}: refusing to "
                             "overwrite files the virtual lab did not write")
        _remove_campaign(out, read_manifest(out))
    out.mkdir(parents=True, exist_ok=True)
    return out


def _remove_campaign(out: Path, manifest: dict) -> None:
    root = out.resolve()
    for entry in manifest.get("files", []):
        for rel in (entry.get("path"), (entry.get("sidecar") or {}).get("path")):
            if not rel:
                continue
            p = (out / rel).resolve()
            if root in p.parents and p.is_file():  # never outside the campaign folder
                p.unlink()
    (out / MANIFEST_NAME).unlink()
    for kind in STREAMS:
        d = out / kind
        if d.is_dir() and not any(d.iterdir()):
            d.rmdir()


# AE metadata lists with one entry per trace live in the side-car; the manifest names them.
_PER_TRACE_KEYS = ("record_start_ns", "record_ids")


def _write_kind(out, kind, pairs, plan, write) -> list:
    folder = out / kind
    folder.mkdir(exist_ok=True)
    entries, used = [], set()
    for i, item in enumerate(pairs):
        record, truth = _check_pair(kind, plan.record_type, i, item)
        suffix = plan.suffix(i)
        stem = plan.stem(i, record)
        while stem in used:  # two records with the same label still get two files
            stem += "_b"
        used.add(stem)
        path = folder / (stem + suffix)
        units = plan.units(i, suffix)
        if plan.writer_takes_units:
            write(record, path, units=units)
        else:
            write(record, path)
        if suffix == ".xlsx":
            _normalise_xlsx(path)
        elif suffix == ".lvm":
            _normalise_lvm(path)
        meta = {k: v for k, v in record.meta.items() if k not in _PER_TRACE_KEYS}
        entry = {"path": PurePosixPath(kind, path.name).as_posix(), "kind": kind,
                 "format": FORMATS[suffix], "sha256": _sha256(path),
                 "bytes": path.stat().st_size, "name": record.name,
                 "run": record.meta.get("run"), "units": units,
                 "meta": jsonio.to_jsonable(meta), "truth": jsonio.to_jsonable(truth)}
        if kind == "ae":
            entry["traces"] = len(record.data)
            entry["channels"] = sorted({tr.id for tr in record.data})
            side = path.with_name(path.name + ".json")
            if not side.is_file():
                raise BitrockError(f"labdata.io.write_ae wrote no side-car {side}")
            entry["sidecar"] = {"path": PurePosixPath(kind, side.name).as_posix(),
                                "sha256": _sha256(side), "bytes": side.stat().st_size}
        else:
            entry["rows"] = int(len(record.data))
            entry["channels"] = [str(c) for c in record.data.columns]
        entries.append(entry)
    return entries


def _kind_task(kind, seed, size, effects, out, runs, rng=None) -> list:
    """Generate and write one kind (in this process or in a worker process)."""
    plan = _PLANS[kind]
    mod = generator_module(plan.module)
    if rng is None:
        rng = spawn_streams(seed)[kind]
    pairs = plan.generate(mod, rng, runs, effects_for(mod, effects), size)
    return _write_kind(Path(out), kind, pairs, plan, getattr(_labdata_io(), plan.writer))


def _worker(*args):
    # Exceptions with a custom __init__ (FormatError) do not survive pickling: send their
    # class and message, and rebuild them in the parent.
    try:
        return "ok", _kind_task(*args)
    except BitrockError as exc:
        return "error", (type(exc).__module__, type(exc).__qualname__, str(exc))


def _rebuild_error(module, qualname, message):
    try:
        cls = getattr(importlib.import_module(module), qualname)
        return cls(message)
    except Exception:  # no single-message constructor: keep the message
        return BitrockError(message)


# Slowest kinds first, so that they start first in a pool.
_COST_ORDER = ("ae", "actuator", "drilloff", "sieve")


def _by_cost(kinds):
    return sorted(kinds, key=_COST_ORDER.index)


def _check_jobs(jobs, n_kinds) -> int:
    if jobs is None:
        return max(1, min(n_kinds, os.cpu_count() or 1))
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InputError(f"jobs: expected a positive integer, got {jobs!r}")
    return min(jobs, n_kinds)


def _mp_context():
    # fork is cheap (no re-import) but unsafe once threads run; spawn is always safe.
    methods = multiprocessing.get_all_start_methods()
    if "fork" in methods and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


def _check_kinds(kinds) -> tuple[str, ...]:
    if kinds is None:
        return STREAMS
    kinds = [kinds] if isinstance(kinds, str) else list(kinds)
    bad = [k for k in kinds if k not in STREAMS]
    if bad or not kinds:
        raise InputError(f"kinds: expected some of {', '.join(STREAMS)}, got "
                         f"{', '.join(map(repr, bad)) or 'none'}")
    return tuple(k for k in STREAMS if k in kinds)  # always in stream order


def _check_pair(kind, record_type, i, item):
    # A generator breaking the interface is a bug, not a user error: say where.
    module = {v: k for k, v in GENERATORS.items()}[kind]
    if not (isinstance(item, tuple) and len(item) == 2):
        raise TypeError(f"labdata.virtuallab.{module}: item {i} is not a (record, truth) tuple")
    record, truth = item
    if not isinstance(record, record_type) or not isinstance(truth, dict):
        raise TypeError(f"labdata.virtuallab.{module}: item {i} is ({type(record).__name__}, "
                        f"{type(truth).__name__}), expected ({record_type.__name__}, dict)")
    return record, truth


def _slug(value) -> str:
    text = f"{value:g}" if isinstance(value, float) else str(value)
    return re.sub(r"[^A-Za-z0-9-]+", "-", text.replace(".", "p")).strip("-") or "x"


def _actuator_stem(i, record) -> str:
    m = record.meta
    parts = [f"{i:03d}", f"{_slug(m.get('element', 'element'))}-{_slug(m.get('rings', 0))}r"]
    for key, unit in (("frequency_hz", "hz"), ("amplitude_mm", "mm"), ("preload_kn", "kn")):
        if m.get(key) is not None:
            parts.append(_slug(_num(m[key])) + unit)
    return "_".join(parts)


def _run_stem(i, record) -> str:
    return f"{i:02d}_{_slug(record.name)}"


def _num(value):
    try:
        return float(value)
    except (TypeError, ValueError):
        return value


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _normalise_xlsx(path: Path) -> None:
    """Rewrite an xlsx with fixed zip-entry times and fixed created/modified properties.

    openpyxl stamps both with the current time, which would make a seed's files differ
    from run to run; the cell contents are untouched.
    """
    with zipfile.ZipFile(path) as zin:
        items = [(info, zin.read(info.filename)) for info in zin.infolist()]
    buf = _stdio.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zout:
        for info, data in items:
            if info.filename == "docProps/core.xml":
                data = re.sub(rb"(<dcterms:(created|modified)[^>]*>)[^<]*(</dcterms:\2>)",
                              rb"\g<1>" + _FIXED_ISO_TIME.encode() + rb"\g<3>", data)
            fixed = zipfile.ZipInfo(info.filename, date_time=_FIXED_ZIP_TIME)
            fixed.compress_type = zipfile.ZIP_DEFLATED
            fixed.external_attr = info.external_attr
            zout.writestr(fixed, data)
    path.write_bytes(buf.getvalue())


_LVM_FIXED = {"Date": "2000/01/01", "Time": "00:00:00.000000"}


def _normalise_lvm(path: Path) -> None:
    """Give an LVM file's header Date/Time fields a fixed value.

    LabVIEW stamps the acquisition date and time in both headers; the writer uses the
    clock, which would make a seed's files differ from run to run. Only header lines
    before the column-name row are touched.
    """
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    for i, line in enumerate(lines):
        if line.startswith("X_Value"):
            break
        fields = line.rstrip("\r\n").split("\t")
        if fields[0] in _LVM_FIXED:
            fixed = _LVM_FIXED[fields[0]]
            ending = line[len(line.rstrip("\r\n")):]
            lines[i] = "\t".join([fields[0]] + [fixed if f else f for f in fields[1:]]) + ending
    new = "".join(lines)
    if new != text:
        path.write_text(new, encoding="utf-8", newline="")


def package_versions() -> dict:
    """Versions of Python and of the packages that shape the campaign's files."""
    from importlib import metadata
    out = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def _bitrock_version(metadata) -> str:
    try:
        return metadata.version("bitrock")
    except metadata.PackageNotFoundError:
        from .. import __version__
        return __version__


def read_manifest(folder) -> dict:
    """Read ``manifest.json`` of a virtual-lab campaign (a folder or the file itself).

    Raises
    ------
    FormatError
        If the manifest is not valid JSON or lacks its ``files`` list.
    FileNotFoundError
        If there is no manifest.
    """
    from ..errors import FormatError
    p = Path(folder)
    if p.is_dir():
        p = p / MANIFEST_NAME
    text = p.read_text(encoding="utf-8")
    try:
        manifest = json.loads(text)
    except json.JSONDecodeError as exc:
        raise FormatError(p, f"not valid JSON: {exc.msg}", line=exc.lineno) from None
    if not isinstance(manifest, dict) or not isinstance(manifest.get("files"), list):
        raise FormatError(p, "not a virtual-lab manifest (no 'files' list)")
    return manifest


def verify_manifest(folder) -> list[tuple[str, str]]:
    """Check every file a campaign's manifest lists against its SHA-256.

    Returns
    -------
    list of (str, str)
        ``(relative path, problem)`` for each missing or changed file; empty when all match.
    """
    folder = Path(folder)
    problems = []
    for entry in read_manifest(folder).get("files", []):
        checks = [(entry.get("path"), entry.get("sha256"))]
        if entry.get("sidecar"):
            checks.append((entry["sidecar"].get("path"), entry["sidecar"].get("sha256")))
        for rel, digest in checks:
            p = folder / str(rel)
            if not p.is_file():
                problems.append((str(rel), "listed in the manifest but missing"))
            elif _sha256(p) != digest:
                problems.append((str(rel), "SHA-256 differs from the manifest (file changed)"))
    return problems
