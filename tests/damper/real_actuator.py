"""Loaders of the measured MR-damper tests in ../shared/real/actuator for the damper tests.

The records are read through the shipped format profiles (`labdata.io.profile`): UTFSM
``{amp}mm{freq}Hz{I}A.txt`` (``0x25`` = 0.25; t [s], x [mm], v [mm/s], F [N]) and UTFPR
``.mat`` (``Tout`` s, ``dist`` mm, ``forc`` N); the UTFPR test list, frequencies and Dahl
parameters come from ``Ensaios.ods`` (`pandas.read_excel`, engine odf). Sources: DanielMaurelE/vRTHS_AMBC_MRdamper (MIT, data by
M. Quiroz, UTFSM) and labcontrol-data/mr-damper (MIT, UTFPR Labcontrol, Zenodo 4445334).
"""
from __future__ import annotations

import re
from pathlib import Path

import pandas as pd

from labdata.io import read_actuator
from labdata.records import ActuatorRecord

PROFILES = Path(__file__).resolve().parents[2] / "examples" / "real" / "profiles"


def utfsm_record(path: Path) -> ActuatorRecord:
    """One UTFSM test, read as a user reads it: through the shipped format profile
    (``examples/real/profiles/utfsm.toml``; amplitude, frequency and current from the file
    name only)."""
    return read_actuator(path, profile=PROFILES / "utfsm.toml")


def utfpr_record(path: Path) -> ActuatorRecord:
    """One UTFPR test through ``examples/real/profiles/utfpr.toml``; no frequency,
    amplitude or preload in the file (the stored ``f`` is a placeholder)."""
    return read_actuator(path, profile=PROFILES / "utfpr.toml")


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
