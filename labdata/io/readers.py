"""One reader per record kind, choosing the format by suffix (or content), and `load`.

=========  ==========================  ================================================
kind       reader                      formats (suffix)
=========  ==========================  ================================================
actuator   `read_actuator`             text (.csv .txt .tsv), LVM (.lvm), TDMS (.tdms),
                                       MATLAB (.mat v5 / v7.3)
drilloff   `read_drilloff`             text, LAS 2.0 (.las), MATLAB
sieve      `read_sieve`                text, Excel (.xlsx .xlsm), ODS (.ods), MATLAB
ae         `read_ae`                   any obspy waveform format but PICKLE
=========  ==========================  ================================================

`load` detects the kind: by suffix for the native formats, by the header columns and
metadata for text files, by the variable names for MATLAB files, by content (magic
bytes) for an unknown suffix.

A format profile (`labdata.io.profile`: ``bitrock-format.toml`` beside the file or in
a folder above it, `labdata.io.profile.use_profile`, or ``profile=``) takes precedence
for the files its entries match: it says what a headerless or foreign-named file
holds. ``profile=False`` reads without any profile.
"""
from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path, PurePath

from ..errors import FormatError
from .assemble import read_source
from .excel import is_xlsx, read_sieve_xlsx
from .las import is_las, read_las
from .lvm import is_lvm, read_lvm
from .matlab import is_mat, read_mat
from .miniseed import read_ae
from .profile import entry_for, profile_for, read_with_entry
from .tdms import is_tdms, read_tdms
from .textformat import parse_text

__all__ = ["read_actuator", "read_drilloff", "read_sieve", "read_ae", "load", "detect_kind",
           "TEXT_SUFFIXES", "AE_SUFFIXES", "KNOWN_SUFFIXES", "MAT_SUFFIXES"]

TEXT_SUFFIXES = (".csv", ".txt", ".tsv")
MAT_SUFFIXES = (".mat",)
AE_SUFFIXES = (".mseed", ".miniseed", ".msd", ".sac", ".segy", ".sgy", ".su", ".gse2",
               ".seg2")
NATIVE = {".lvm": "actuator", ".tdms": "actuator", ".las": "drilloff", ".xlsx": "sieve",
          ".xlsm": "sieve"}
VALLEN_SUFFIXES = (".tradb", ".pridb")   # Vallen AE databases (labdata.io.vallen)
# a folder's .pridb is read with its .tradb partner, not on its own
KNOWN_SUFFIXES = TEXT_SUFFIXES + MAT_SUFFIXES + tuple(NATIVE) + AE_SUFFIXES + (".tradb",)


def _suffix(source) -> str:
    name = source if isinstance(source, (str, PurePath)) else getattr(source, "name", "")
    return PurePath(str(name)).suffix.lower() if name else ""


def _buffered(source):
    """Bytes for a non-path source (so content can be sniffed and read once)."""
    if isinstance(source, (str, PurePath)):
        return source
    raw, name = read_source(source)
    import io
    buf = io.BytesIO(raw)
    buf.name = name
    return buf


def read_actuator(source, qc: bool = True, profile=None):
    """Read an actuator record (`ActuatorRecord`) from text, LVM, TDMS or MATLAB.

    Parameters
    ----------
    source : str, path or file
        The file; the format follows the suffix, else the content.
    qc : bool
        Attach the QC flags (`labdata.qc.check`).
    profile : FormatProfile, path or False, optional
        Column map (`labdata.io.profile`); default: the active one or the
        ``bitrock-format.toml`` found beside the file; False: none.
    """
    entry = entry_for(source, profile)
    if entry is not None:
        return read_with_entry(source, entry, "actuator", qc=qc)
    with _unmatched_hint(source, profile):
        return _read_actuator(source, qc)


def _read_actuator(source, qc):
    sfx = _suffix(source)
    if sfx == ".lvm":
        return read_lvm(source, qc=qc)
    if sfx == ".tdms":
        return read_tdms(source, qc=qc)
    if sfx in MAT_SUFFIXES:
        return read_mat(source, "actuator", qc=qc)
    if sfx in TEXT_SUFFIXES:
        return parse_text(source, "actuator", qc=qc)
    source = _buffered(source)
    raw = _head(source)
    if is_lvm(raw):
        return read_lvm(source, qc=qc)
    if is_tdms(raw):
        return read_tdms(source, qc=qc)
    if is_mat(raw):
        return read_mat(source, "actuator", qc=qc)
    return parse_text(source, "actuator", qc=qc)


def read_drilloff(source, qc: bool = True, profile=None):
    """Read a drill-off log (`DrillOffLog`) from text, LAS 2.0 or MATLAB (``profile``:
    see `read_actuator`)."""
    entry = entry_for(source, profile)
    if entry is not None:
        return read_with_entry(source, entry, "drilloff", qc=qc)
    sfx = _suffix(source)
    if sfx == ".las":
        return read_las(source, qc=qc)
    if sfx in MAT_SUFFIXES:
        return read_mat(source, "drilloff", qc=qc)
    if sfx in TEXT_SUFFIXES:
        return parse_text(source, "drilloff", qc=qc)
    source = _buffered(source)
    head = _head(source)
    if is_las(head):
        return read_las(source, qc=qc)
    if is_mat(head):
        return read_mat(source, "drilloff", qc=qc)
    return parse_text(source, "drilloff", qc=qc)


def read_sieve(source, qc: bool = True, profile=None):
    """Read a sieve result (`SieveResult`) from text, an Excel workbook or MATLAB
    (``profile``: see `read_actuator`)."""
    entry = entry_for(source, profile)
    if entry is not None:
        return read_with_entry(source, entry, "sieve", qc=qc)
    sfx = _suffix(source)
    if sfx in (".xlsx", ".xlsm", ".ods"):
        return read_sieve_xlsx(source, qc=qc)
    if sfx in MAT_SUFFIXES:
        return read_mat(source, "sieve", qc=qc)
    if sfx in TEXT_SUFFIXES:
        return parse_text(source, "sieve", qc=qc)
    source = _buffered(source)
    head = _head(source)
    if is_xlsx(head):
        return read_sieve_xlsx(source, qc=qc)
    if is_mat(head):
        return read_mat(source, "sieve", qc=qc)
    return parse_text(source, "sieve", qc=qc)


def _head(source, n=64) -> bytes:
    if isinstance(source, (str, PurePath)):
        with open(source, "rb") as f:
            return f.read(n)
    pos = source.tell()
    head = source.read(n)
    source.seek(pos)
    return head if isinstance(head, bytes) else head.encode()


def detect_kind(path, profile=None) -> str:
    """Record kind of a file: its profile entry, the suffix for native formats, the
    header for text, the variable names for MATLAB, else the content.

    Raises
    ------
    FormatError
        Nothing recognises the file.
    """
    p = Path(path)
    entry = entry_for(p, profile)
    if entry is not None:
        return entry.kind or read_with_entry(p, entry, qc=False).kind
    sfx = p.suffix.lower()
    if sfx in NATIVE:
        return NATIVE[sfx]
    if sfx in VALLEN_SUFFIXES:
        return "ae"
    if sfx in TEXT_SUFFIXES:
        return _text_kind(p)
    head = _head(p)
    if sfx in MAT_SUFFIXES or is_mat(head):
        return read_mat(p, qc=False).kind
    if is_lvm(head) or is_tdms(head):
        return "actuator"
    if is_las(head):
        return "drilloff"
    if is_xlsx(head):
        return "sieve"
    if sfx in AE_SUFFIXES:
        return "ae"
    from .miniseed import detect_waveform_format, looks_like_pickle
    if looks_like_pickle(p):
        detect_waveform_format(p)  # raises the pickle refusal
    try:
        detect_waveform_format(p)
    except FormatError:
        raise FormatError(p, f"unrecognised file (suffix {sfx or 'none'!r}): not a lab text "
                          f"file, LVM, TDMS, LAS, xlsx, MATLAB or a waveform format obspy "
                          f"reads; a format profile (bitrock-format.toml or --format FILE) "
                          f"can map a text or MATLAB file") from None
    return "ae"


def _text_kind(p: Path) -> str:
    from .assemble import text_of
    from .textformat import _split, parse_header, sniff_delimiter, sniff_text_kind
    with open(p, "rb") as f:
        raw = f.read(1 << 16)
    text = text_of(raw, str(p))
    meta, _, _, header_line, body = _split(text, str(p))
    if header_line is None:
        raise FormatError(p, "no header row: the file holds only metadata lines")
    header = body.split("\n", 1)[0].rstrip("\r")
    names = parse_header(header, sniff_delimiter(header), str(p), header_line)
    return sniff_text_kind(names, meta, str(p))


_READERS = {"actuator": read_actuator, "drilloff": read_drilloff, "sieve": read_sieve}


def load(path, qc: bool = True, profile=None):
    """Load any lab file into its typed record, detecting the kind (`detect_kind`).

    ``profile``: a format profile (path or `labdata.io.profile.FormatProfile`) for
    files that do not name their columns; default: the active one
    (`labdata.io.profile.use_profile`, ``--format``) or ``bitrock-format.toml`` beside
    the file; False: none.
    """
    entry = entry_for(path, profile)
    if entry is not None:
        return read_with_entry(path, entry, qc=qc)
    with _unmatched_hint(path, profile):
        if Path(path).suffix.lower() in MAT_SUFFIXES:
            return read_mat(path, qc=qc)
        kind = detect_kind(path, profile=False)
        if kind == "ae" and _suffix(path) in VALLEN_SUFFIXES:
            from .vallen import read_vallen
            return read_vallen(path, qc=qc)
        if kind == "ae":
            return read_ae(path, qc=qc)
        return _READERS[kind](path, qc=qc, profile=False)


@contextmanager
def _unmatched_hint(source, profile):
    """A file a format profile applies to but no entry of it matches, and that fails to
    load: the error says so (the user may have expected the profile to map it)."""
    try:
        yield
    except FormatError as exc:
        prof = profile_for(source, profile) if profile is not False else None
        if prof is None or exc.path is None:
            raise
        name = PurePath(str(getattr(source, "name", source))).name
        globs = "; ".join(f"{e.label}: {', '.join(e.globs)}" for e in prof.entries)
        raise type(exc)(exc.path, f"{exc.problem} [the format profile {prof.path} has no "
                        f"entry for {name!r}; its globs: {globs}]", line=exc.line,
                        channel=exc.channel) from None
