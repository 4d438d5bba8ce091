"""Stable JSON output for the CLI: numpy scalars and arrays, NaN as null, sorted keys."""
from __future__ import annotations

import json
import math
from pathlib import PurePath

import numpy as np

__all__ = ["to_jsonable", "dumps"]


def to_jsonable(obj):
    """Turn numpy/pandas objects into plain JSON types; NaN and inf become None."""
    import pandas as pd
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, pd.DataFrame):
        return [to_jsonable(r) for r in obj.to_dict(orient="records")]
    if isinstance(obj, pd.Series):
        return to_jsonable(obj.to_dict())
    if isinstance(obj, np.ndarray):
        return [to_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, (str, int, bool)) or obj is None:
        return obj
    if isinstance(obj, PurePath):
        return str(obj)
    if hasattr(obj, "to_dict"):
        return to_jsonable(obj.to_dict())
    return str(obj)


def dumps(obj, indent=2) -> str:
    """JSON text of ``obj`` with sorted keys (stable for scripts)."""
    return json.dumps(to_jsonable(obj), indent=indent, sort_keys=True, allow_nan=False)
