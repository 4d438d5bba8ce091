"""A campaign: every lab file in a folder, loaded, with one index row per record.

`load_campaign` walks the folder recursively in sorted order and loads each file
whose suffix a `labdata.io` reader claims. A file that fails is recorded in
``failures`` with its error message and the walk goes on (``strict=True`` raises the
first failure instead). AE side-cars (``*.json``) and ``manifest.json`` are not
records; other unknown suffixes, hidden files and ``.tdms_index`` files are listed in
``skipped``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from .errors import BitrockError, InputError
from .io import load
from .io.readers import KNOWN_SUFFIXES

__all__ = ["Campaign", "load_campaign", "INDEX_META", "INDEX_COLUMNS"]

# Metadata copied into the index when a record has them (canonical keys).
INDEX_META = ("run", "sample", "element", "rings", "frequency_hz", "amplitude_mm",
              "preload_kn", "sample_rate_hz", "compliance", "bit_diameter_mm", "cutters",
              "rated_rpm", "ucs_mpa", "wob_kn", "dry_mass_g", "gain_db", "trigger_v",
              "sensor")
INDEX_COLUMNS = ("kind", "path", "file", "name", "format", "rows", "duration_s") + INDEX_META \
    + ("n_qc_info", "n_qc_warnings", "n_qc_errors", "qc_codes", "ok")

_NOT_RECORDS = {"manifest.json"}


@dataclass
class Campaign:
    """Records of a folder, their index and what could not be loaded.

    Attributes
    ----------
    folder : str
        The folder walked.
    records : list of Record
        Loaded records, in path order.
    index : pandas.DataFrame
        One row per record (`INDEX_COLUMNS`): kind, path, name, key metadata, QC counts
        and the sorted, comma-separated QC codes.
    failures : list of (str, str)
        ``(path, message)`` of each file that failed to load.
    skipped : list of str
        Files that are not lab records (side-cars, manifest, unknown suffixes).
    """

    folder: str
    records: list = field(default_factory=list)
    index: pd.DataFrame = field(default_factory=lambda: pd.DataFrame(columns=INDEX_COLUMNS))
    failures: list = field(default_factory=list)
    skipped: list = field(default_factory=list)

    def by_kind(self, kind: str) -> list:
        """Records of one kind (``actuator``, ``drilloff``, ``sieve``, ``ae``)."""
        return [r for r in self.records if r.kind == kind]

    def __len__(self):
        return len(self.records)


def _index_row(rec, folder: Path) -> dict:
    s = rec.summary()
    row = {"kind": rec.kind, "path": rec.source, "name": rec.name,
           "format": rec.provenance.get("format"),
           "rows": s.get("rows", s.get("traces")), "duration_s": s.get("duration_s")}
    try:
        row["file"] = str(Path(rec.source).relative_to(folder))
    except ValueError:
        row["file"] = rec.source
    for k in INDEX_META:
        row[k] = rec.meta.get(k)
    sev = [f.severity for f in rec.qc]
    row["n_qc_info"] = sev.count("info")
    row["n_qc_warnings"] = sev.count("warning")
    row["n_qc_errors"] = sev.count("error")
    row["qc_codes"] = ",".join(sorted({f.code for f in rec.qc}))
    row["ok"] = rec.ok
    return row


def _is_candidate(p: Path) -> bool | None:
    """True: try to load; False: skip silently listed; None: skipped (unknown)."""
    if p.name.startswith(".") or p.name in _NOT_RECORDS:
        return False
    sfx = p.suffix.lower()
    if sfx == ".json" or sfx == ".tdms_index":
        return False
    return sfx in KNOWN_SUFFIXES or None


def load_campaign(folder, strict: bool = False, qc: bool = True) -> Campaign:
    """Load every lab file under ``folder`` (recursively) into a `Campaign`.

    Parameters
    ----------
    folder : str or path
        Campaign folder.
    strict : bool
        Raise the first failure instead of collecting it.
    qc : bool
        Run the QC checks (`labdata.qc.check`) on every record.

    Raises
    ------
    InputError
        ``folder`` is not a folder.
    BitrockError, OSError
        With ``strict=True``, the first file that fails.
    """
    root = Path(folder)
    if not root.is_dir():
        raise InputError(f"load_campaign: {str(folder)!r} is not a folder")
    camp = Campaign(folder=str(root))
    rows = []
    from .io.profile import ignored_by
    for p in sorted(q for q in root.rglob("*") if q.is_file()):
        cand = _is_candidate(p)
        if not cand or ignored_by(p) is not None:   # a profile's ``ignore`` globs
            camp.skipped.append(str(p))
            continue
        try:
            rec = load(p, qc=qc)
        except Exception as exc:  # one bad file must not stop the campaign
            if strict:
                raise
            msg = str(exc) if isinstance(exc, (BitrockError, OSError)) else \
                f"{p}: unexpected {type(exc).__name__} in the loader: {exc}"
            camp.failures.append((str(p), msg))
            continue
        camp.records.append(rec)
        rows.append(_index_row(rec, root))
    camp.index = pd.DataFrame(rows, columns=list(INDEX_COLUMNS))
    return camp
