"""NI TDMS files (npTDMS): the actuator rig's binary export.

Layout written and read: one group (the first group holding the required channels is
used when reading); channels named ``<quantity>_<unit>`` or plain names with the unit
in the channel property ``unit_string`` (or ``NI_UnitDescription``). Time is a
``time_*`` channel when present, otherwise ``wf_start_offset + i * wf_increment`` of the
first channel (``wf_increment`` also gives ``sample_rate_hz`` when the metadata lacks
it). Metadata are the file (root) properties overlaid by the group properties, minus
TDMS bookkeeping (``name``, ``NI_*``, ``wf_*``, ``unit_string``); values that TDMS
cannot type (None, lists, dicts) are written as a string ``json:<JSON>`` and decoded
on reading.
"""
from __future__ import annotations

import io
import json

import numpy as np
import pandas as pd

from ..errors import FormatError, InputError
from ..jsonio import to_jsonable
from .assemble import build_record, read_source
from .naming import channel_quantity, check_units_map, parse_name
from .textformat import out_frame

__all__ = ["read_tdms", "write_tdms", "is_tdms", "GROUP"]

GROUP = "actuator"
MAGIC = (b"TDSm", b"TDSh")
_SKIP_PROPS = {"name", "unit_string", "NI_UnitDescription", "description", "bitrock_kind"}
_JSON = "json:"


def is_tdms(raw: bytes) -> bool:
    return raw[:4] in MAGIC


def _prop_value(v):
    if isinstance(v, str) and v.startswith(_JSON):
        try:
            return json.loads(v[len(_JSON):])
        except ValueError:
            return v
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.datetime64):
        return str(v)
    return v


def _meta(props: dict) -> dict:
    return {k: _prop_value(v) for k, v in props.items()
            if k not in _SKIP_PROPS and not k.startswith(("NI_", "wf_"))}


def read_tdms(source, qc: bool = True):
    """Read an actuator record from a TDMS file (see module doc).

    Raises
    ------
    FormatError
        Not a TDMS file, corrupt or truncated segments, no group with the required
        channels, channels of unequal length, unknown units.
    """
    from nptdms import TdmsFile
    raw, path = read_source(source)
    if not raw:
        raise FormatError(path, "empty file")
    if not is_tdms(raw):
        raise FormatError(path, "not a TDMS file (no 'TDSm' lead-in)")
    try:
        f = TdmsFile.read(io.BytesIO(raw))
    except Exception as exc:  # npTDMS raises ValueError, struct.error, EOFError, ...
        raise FormatError(path, f"corrupt or truncated TDMS file: {type(exc).__name__}: "
                          f"{exc}") from None
    groups = f.groups()
    if not groups:
        raise FormatError(path, "TDMS file has no group")
    group = _pick_group(groups)
    chans = group.channels()
    if not chans:
        raise FormatError(path, f"TDMS group {group.name!r} has no channel",
                          channel=group.name)
    cols, lengths = {}, {}
    for c in chans:
        name = c.name
        unit = str(c.properties.get("unit_string", c.properties.get("NI_UnitDescription",
                                                                     "")) or "").strip()
        q, u = parse_name(name)
        if q is None and unit:
            name = f"{channel_quantity(name)}_{unit}"
        elif q is not None and unit and unit != name[len(q.name) + 1:]:
            raise FormatError(path, f"channel {c.name!r} is named with unit "
                              f"{name[len(q.name) + 1:]!r} but its unit_string is {unit!r}",
                              channel=c.name)
        data = c[:]
        if data.dtype.kind == "M":  # absolute time stamps: seconds from the first one
            data = (data - data[0]) / np.timedelta64(1, "ns") * 1e-9 if len(data) else \
                np.zeros(0)
            name = "time_s"
        elif data.dtype.kind not in "fiub":
            data = np.asarray(data).astype(str)
        cols[name] = data
        lengths[name] = len(data)
    if len(set(lengths.values())) > 1:
        raise FormatError(path, f"channels of unequal length {lengths} (truncated file?)",
                          channel=group.name)
    df = pd.DataFrame(cols)
    defaults = {}
    first = chans[0]
    inc = first.properties.get("wf_increment")
    if inc is not None and not (np.isfinite(float(inc)) and float(inc) > 0):
        raise FormatError(path, f"wf_increment = {inc} s is not a positive sample interval",
                          channel=first.name)
    if not any(str(k).lower().startswith("time") for k in df.columns):
        if inc is None:
            raise FormatError(path, "no time channel and no wf_increment: time is unknown",
                              channel=first.name)
        t0 = float(first.properties.get("wf_start_offset", 0.0))
        df.insert(0, "time_s", t0 + np.arange(len(df)) * float(inc))
    if inc:
        defaults["sample_rate_hz"] = 1.0 / float(inc)
    meta = _meta(f.properties)
    meta.update(_meta(group.properties))
    return build_record("actuator", df, meta, path, "tdms", raw, meta_defaults=defaults,
                        extra_provenance={"tdms_group": group.name}, qc=qc)


def _pick_group(groups):
    for g in groups:
        qs = {parse_name(c.name)[0].name if parse_name(c.name)[0] else None
              for c in g.channels()}
        units = {c.properties.get("unit_string") for c in g.channels()}
        if "force" in qs or "displacement" in qs or (units - {None, ""}):
            return g
    return groups[0]


def _prop(v):
    if v is None or isinstance(v, (list, tuple, dict)):
        return _JSON + json.dumps(to_jsonable(v), sort_keys=True)
    if isinstance(v, np.generic):
        return v.item()
    return v


def write_tdms(record, path, units=None):
    """Write an actuator record as TDMS: one group ``actuator``, one channel per column.

    Parameters
    ----------
    record : ActuatorRecord
        The record to write.
    path : str or path
        Output ``.tdms`` file.
    units : dict, optional
        Quantity -> unit to write in (``{"force": "N"}``).
    """
    from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter
    umap = check_units_map(units)
    df = out_frame(record.data, umap)
    fs = record.meta.get("sample_rate_hz")
    if fs:
        inc = 1.0 / float(fs)
    else:
        t = record.data["time_s"].to_numpy(float)
        inc = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    from .textformat import out_meta
    meta = dict(out_meta(record.meta, umap))
    root = RootObject(properties={"name": str(record.name), "bitrock_kind": record.kind})
    group = GroupObject(GROUP, properties={k: _prop(v) for k, v in meta.items()})
    objs = [root, group]
    for c in df.columns:
        q, _ = parse_name(str(c))
        unit = str(c)[len(q.name) + 1:] if q is not None and str(c) != q.name else ""
        data = df[c].to_numpy()
        if data.dtype.kind not in "fiub":
            data = np.asarray([str(x) for x in df[c]], dtype=object)
        props = {"unit_string": unit, "wf_increment": inc, "wf_start_offset": 0.0,
                 "wf_samples": len(df)}
        objs.append(ChannelObject(GROUP, str(c), data, properties=props))
    try:
        with TdmsWriter(path) as w:
            w.write_segment(objs)
    except TypeError as exc:
        raise InputError(f"write_tdms: cannot write {path}: {exc}") from None
    return path
