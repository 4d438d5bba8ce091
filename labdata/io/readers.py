"""One reader per record kind, choosing the format by suffix (or content), and `load`.

=========  ==========================  =====================================
kind       reader                      formats (suffix)
=========  ==========================  =====================================
actuator   `read_actuator`             text (.csv .txt), LVM (.lvm), TDMS (.tdms)
drilloff   `read_drilloff`             text (.csv .txt), LAS 2.0 (.las)
sieve      `read_sieve`                text (.csv .txt), Excel (.xlsx .xlsm)
ae         `read_ae`                   any obspy waveform format but PICKLE
=========  ==========================  =====================================

`load` detects the kind: by suffix for the native formats, by the header columns and
metadata for text files, by content (magic bytes) for an unknown suffix.
"""
from __future__ import annotations

from pathlib import Path, PurePath

from ..errors import FormatError
from .assemble import read_source
from .excel import is_xlsx, read_sieve_xlsx
from .las import is_las, read_las
from .lvm import is_lvm, read_lvm
from .miniseed import read_ae
from .tdms import is_tdms, read_tdms
from .textformat import parse_text

__all__ = ["read_actuator", "read_drilloff", "read_sieve", "read_ae", "load", "detect_kind",
           "TEXT_SUFFIXES", "AE_SUFFIXES", "KNOWN_SUFFIXES"]

TEXT_SUFFIXES = (".csv", ".txt")
AE_SUFFIXES = (".mseed", ".miniseed", ".msd", ".sac", ".segy", ".sgy", ".su", ".gse2",
               ".seg2")
NATIVE = {".lvm": "actuator", ".tdms": "actuator", ".las": "drilloff", ".xlsx": "sieve",
          ".xlsm": "sieve"}
VALLEN_SUFFIXES = (".tradb", ".pridb")   # Vallen AE databases (labdata.io.vallen)
# a folder's .pridb is read with its .tradb partner, not on its own
KNOWN_SUFFIXES = TEXT_SUFFIXES + tuple(NATIVE) + AE_SUFFIXES + (".tradb",)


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


def read_actuator(source, qc: bool = True):
    """Read an actuator record (`ActuatorRecord`) from text, LVM or TDMS.

    Parameters
    ----------
    source : str, path or file
        The file; the format follows the suffix, else the content.
    """
    sfx = _suffix(source)
    if sfx == ".lvm":
        return read_lvm(source, qc=qc)
    if sfx == ".tdms":
        return read_tdms(source, qc=qc)
    if sfx in TEXT_SUFFIXES:
        return parse_text(source, "actuator", qc=qc)
    source = _buffered(source)
    raw = _head(source)
    if is_lvm(raw):
        return read_lvm(source, qc=qc)
    if is_tdms(raw):
        return read_tdms(source, qc=qc)
    return parse_text(source, "actuator", qc=qc)


def read_drilloff(source, qc: bool = True):
    """Read a drill-off log (`DrillOffLog`) from text or LAS 2.0."""
    sfx = _suffix(source)
    if sfx == ".las":
        return read_las(source, qc=qc)
    if sfx in TEXT_SUFFIXES:
        return parse_text(source, "drilloff", qc=qc)
    source = _buffered(source)
    if is_las(_head(source)):
        return read_las(source, qc=qc)
    return parse_text(source, "drilloff", qc=qc)


def read_sieve(source, qc: bool = True):
    """Read a sieve result (`SieveResult`) from text or an Excel workbook."""
    sfx = _suffix(source)
    if sfx in (".xlsx", ".xlsm"):
        return read_sieve_xlsx(source, qc=qc)
    if sfx in TEXT_SUFFIXES:
        return parse_text(source, "sieve", qc=qc)
    source = _buffered(source)
    if is_xlsx(_head(source)):
        return read_sieve_xlsx(source, qc=qc)
    return parse_text(source, "sieve", qc=qc)


def _head(source, n=64) -> bytes:
    if isinstance(source, (str, PurePath)):
        with open(source, "rb") as f:
            return f.read(n)
    pos = source.tell()
    head = source.read(n)
    source.seek(pos)
    return head if isinstance(head, bytes) else head.encode()


def detect_kind(path) -> str:
    """Record kind of a file: suffix for native formats, header for text, else content.

    Raises
    ------
    FormatError
        Nothing recognises the file.
    """
    p = Path(path)
    sfx = p.suffix.lower()
    if sfx in NATIVE:
        return NATIVE[sfx]
    if sfx in VALLEN_SUFFIXES:
        return "ae"
    if sfx in TEXT_SUFFIXES:
        return _text_kind(p)
    head = _head(p)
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
                          f"file, LVM, TDMS, LAS, xlsx or a waveform format obspy "
                          f"reads") from None
    return "ae"


def _text_kind(p: Path) -> str:
    from .assemble import text_of
    from .textformat import _split, sniff_text_kind
    with open(p, "rb") as f:
        raw = f.read(1 << 16)
    text = text_of(raw, str(p))
    meta, _, _, header_line, body = _split(text, str(p))
    if header_line is None:
        raise FormatError(p, "no header row: the file holds only metadata lines")
    header = body.split("\n", 1)[0].rstrip("\r")
    sep = "\t" if "," not in header and "\t" in header else ","
    return sniff_text_kind([h.strip() for h in header.split(sep)], meta, str(p))


_READERS = {"actuator": read_actuator, "drilloff": read_drilloff, "sieve": read_sieve}


def load(path, qc: bool = True):
    """Load any lab file into its typed record, detecting the kind (`detect_kind`)."""
    kind = detect_kind(path)
    if kind == "ae" and _suffix(path) in VALLEN_SUFFIXES:
        from .vallen import read_vallen
        return read_vallen(path, qc=qc)
    if kind == "ae":
        return read_ae(path, qc=qc)
    return _READERS[kind](path, qc=qc)
