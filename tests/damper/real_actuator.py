"""Loaders of the measured MR-damper tests in ../shared/real/actuator for the damper tests.

The labdata column maps for these headerless files are another piece of work; here the files
are read directly: UTFSM ``{amp}mm{freq}Hz{I}A.txt`` (``0x25`` = 0.25) with `numpy.loadtxt`
(t [s], x [mm], v [mm/s], F [N]); UTFPR ``.mat`` with `scipy.io.loadmat` (``Tout`` s, ``dist``
mm, ``forc`` N), and the UTFPR test list, frequencies and Dahl parameters from ``Ensaios.ods``
(`pandas.read_excel`, engine odf). Sources: DanielMaurelE/vRTHS_AMBC_MRdamper (MIT, data by
M. Quiroz, UTFSM) and labcontrol-data/mr-damper (MIT, UTFPR Labcontrol, Zenodo 4445334).
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd

from labdata.records import ActuatorRecord

UTFSM_NAME = re.compile(r"^(?P<amp>[0-9x]+)mm(?P<freq>[0-9x]+)Hz(?P<cur>[0-9x]+)A\.txt$")


def _num(text):
    return float(text.replace("0x", "0.").replace(",", "."))


def utfsm_record(path: Path) -> ActuatorRecord:
    """One UTFSM test; metadata (amplitude, frequency, current) from the file name only."""
    m = UTFSM_NAME.match(path.name)
    d = np.loadtxt(path)
    data = pd.DataFrame({"time_s": d[:, 0], "displacement_mm": d[:, 1],
                         "velocity_mm_s": d[:, 2], "force_kN": d[:, 3] * 1e-3})
    meta = {"record": path.stem, "amplitude_mm": _num(m["amp"]),
            "frequency_hz": _num(m["freq"]), "current_a": _num(m["cur"])}
    return ActuatorRecord(data=data, meta=meta, source=str(path),
                          provenance={"format": "utfsm-txt (test loader)"})


def utfpr_record(path: Path) -> ActuatorRecord:
    """One UTFPR test; no frequency, amplitude or preload in the file (the stored ``f`` is a
    placeholder)."""
    from scipy.io import loadmat
    m = loadmat(path)
    data = pd.DataFrame({"time_s": np.ravel(m["Tout"]).astype(float),
                         "displacement_mm": np.ravel(m["dist"]).astype(float),
                         "force_kN": np.ravel(m["forc"]).astype(float) * 1e-3})
    return ActuatorRecord(data=data, meta={"record": path.stem}, source=str(path),
                          provenance={"format": "utfpr-mat (test loader)"})


def _first_number(text):
    m = re.search(r"[-+]?\d+(?:[.,]\d+)?", str(text))
    return None if m is None else float(m.group(0).replace(",", "."))


def ensaios_table(folder: Path) -> pd.DataFrame:
    """Tests listed in ``Ensaios.ods`` (sheets 1, 3, 4, 5; sheet 2 repeats names of sheet 1
    that match no file unambiguously): file, sheet frequency [Hz] and Dahl parameters
    ``rho`` [1/mm], ``kx`` [N s/mm], ``kw`` [N] (``F = kx v + kw w``, ``w' = rho (v - |v| w)``)."""
    sheets = pd.read_excel(folder / "Ensaios.ods", engine="odf", sheet_name=None, header=None)
    rows = []
    for sheet in ("Planilha1", "Planilha3", "Planilha4", "Planilha5"):
        v = sheets[sheet]
        for i in range(v.shape[0]):
            for j in range(v.shape[1]):
                name = str(v.iat[i, j]).strip()
                if not re.match(r"^(Ensaio|Exp)[\w.]*$", name):
                    continue
                col = [str(c) for c in v.iloc[i + 1:i + 24, j].tolist()]
                freq = next((_first_number(c) for c in col if "Hz" in c), None)
                path = folder / (name[0].lower() + name[1:] + ".mat")
                dahl = [_first_number(c) for c in col[19:22]]
                rows.append({"name": name, "sheet": sheet, "path": path, "exists": path.is_file(),
                             "frequency_hz": freq, "rho_1_mm": dahl[0], "kx_Ns_mm": dahl[1],
                             "kw_N": dahl[2]})
    return pd.DataFrame(rows)
