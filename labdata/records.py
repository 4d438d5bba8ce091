"""Typed records: what every loader returns, one object per file.

Each record holds its data (a DataFrame with canonical, unit-suffixed column
names from `labdata.nomenclature`, or an obspy Stream for AE), its typed
metadata (canonical keys, converted units; unknown keys are kept as read,
typed), the source path, provenance (SHA-256, format, the original column
names and units) and the quality-control flags raised on it.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import pandas as pd

__all__ = ["QCFlag", "Record", "ActuatorRecord", "DrillOffLog", "SieveResult", "AEHits",
           "SEVERITIES"]

SEVERITIES = ("info", "warning", "error")


@dataclass(frozen=True)
class QCFlag:
    """One quality-control finding on a record.

    Attributes
    ----------
    code : str
        Stable machine-readable name (``clipping``, ``dropout``, ``time_not_monotonic``,
        ``rate_jitter``, ``drift``, ``amplitude_shortfall``, ``frequency_mismatch``,
        ``sieve_mass_loss``, ...).
    severity : str
        ``info``, ``warning`` or ``error``.
    message : str
        Plain-language description with the numbers.
    channel : str or None
        Column or channel concerned.
    value : float or None
        The measured figure behind the flag (units in ``message``).
    """

    code: str
    severity: str
    message: str
    channel: str | None = None
    value: float | None = None

    def __post_init__(self):
        if self.severity not in SEVERITIES:
            raise ValueError(f"QCFlag severity {self.severity!r} not in {SEVERITIES}")

    def to_dict(self) -> dict:
        return {"code": self.code, "severity": self.severity, "message": self.message,
                "channel": self.channel, "value": self.value}


@dataclass
class Record:
    """Base of all records. ``data`` is a DataFrame (AE: an obspy Stream)."""

    kind: ClassVar[str] = "record"
    data: Any
    meta: dict[str, Any] = field(default_factory=dict)
    source: str = "<memory>"
    provenance: dict[str, Any] = field(default_factory=dict)
    qc: list[QCFlag] = field(default_factory=list)

    @property
    def name(self) -> str:
        """Record identifier: the ``run``/``sample`` metadata or the file stem."""
        for key in ("run", "sample", "record"):
            if self.meta.get(key):
                return str(self.meta[key])
        from pathlib import PurePath
        return PurePath(self.source).stem

    @property
    def ok(self) -> bool:
        """True when no QC flag has severity ``error``."""
        return not any(f.severity == "error" for f in self.qc)

    def flag(self, code, severity, message, channel=None, value=None) -> QCFlag:
        f = QCFlag(code, severity, message, channel, None if value is None else float(value))
        self.qc.append(f)
        return f

    def summary(self) -> dict:
        """JSON-ready summary (kind, source, metadata, channels, duration, QC)."""
        out = {"kind": self.kind, "source": self.source, "name": self.name,
               "meta": _jsonable(self.meta), "qc": [f.to_dict() for f in self.qc]}
        if isinstance(self.data, pd.DataFrame):
            out["channels"] = list(map(str, self.data.columns))
            out["rows"] = int(len(self.data))
            if "time_s" in self.data and len(self.data):
                t = self.data["time_s"]
                out["duration_s"] = float(t.max() - t.min())
        out["sha256"] = self.provenance.get("sha256")
        out["format"] = self.provenance.get("format")
        return out


@dataclass
class ActuatorRecord(Record):
    """One sinusoidal actuator test: ``time_s, displacement_mm, force_kN[, velocity_mm_s]``."""

    kind: ClassVar[str] = "actuator"


@dataclass
class DrillOffLog(Record):
    """One drill-off run: ``time_s, depth_mm, wob_kN`` and optional channels."""

    kind: ClassVar[str] = "drilloff"


@dataclass
class SieveResult(Record):
    """One cuttings sample: ``aperture_um, retained_g`` (aperture 0 = the pan)."""

    kind: ClassVar[str] = "sieve"


@dataclass
class AEHits(Record):
    """Triggered AE hits of one run as an obspy ``Stream`` (one trace per channel per hit).

    ``meta`` holds the side-car keys (``gain_db``, ``trigger_v``, ``sensor``,
    ``pretrigger_samples``, ``record_start_ns``).
    """

    kind: ClassVar[str] = "ae"

    def summary(self) -> dict:
        out = super().summary()
        st = self.data
        out["traces"] = len(st)
        out["channels"] = sorted({tr.id for tr in st})
        if len(st):
            t0 = min(tr.stats.starttime for tr in st)
            t1 = max(tr.stats.endtime for tr in st)
            out["duration_s"] = float(t1 - t0)
            out["sampling_rate_hz"] = float(st[0].stats.sampling_rate)
        return out


def _jsonable(obj):
    import numpy as np
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, (str, int, float, bool)) or obj is None:
        return obj
    return str(obj)
