"""Writer argument errors: each refused case names the argument and what is allowed."""
import pandas as pd
import pytest
from obspy import Stream

from labdata.errors import InputError
from labdata.io import write_actuator, write_ae, write_drilloff, write_sieve
from labdata.records import ActuatorRecord, AEHits, DrillOffLog, SieveResult


def _act(extra=None):
    df = pd.DataFrame({"time_s": [0.0, 0.5, 1.0], "displacement_mm": [0.0, 1, 0],
                       "force_kN": [1.0, 2, 1]})
    for k, v in (extra or {}).items():
        df[k] = v
    return ActuatorRecord(df, {})


def test_text_column_refused_by_numeric_formats(tmp_path):
    rec = _act({"note": ["a", "b", "c"]})
    with pytest.raises(InputError, match=r"write_lvm: column 'note' is not numeric"):
        write_actuator(rec, tmp_path / "a.lvm")
    log = DrillOffLog(pd.DataFrame({"time_s": [0.0, 1], "depth_mm": [0.0, 1],
                                    "wob_kN": [1.0, 1], "note": ["x", "y"]}), {})
    with pytest.raises(InputError, match=r"write_las: column 'note' is not numeric"):
        write_drilloff(log, tmp_path / "d.las")


def test_missing_time_column(tmp_path):
    rec = ActuatorRecord(pd.DataFrame({"displacement_mm": [0.0], "force_kN": [1.0]}), {})
    with pytest.raises(InputError, match=r"write_lvm: the record has no time column"):
        write_actuator(rec, tmp_path / "a.lvm")
    # a depth-indexed log is written indexed by depth; one with neither is refused
    log = DrillOffLog(pd.DataFrame({"wob_kN": [1.0]}), {})
    with pytest.raises(InputError, match=r"write_las: the log has neither a time nor a "
                                         r"depth column"):
        write_drilloff(log, tmp_path / "d.las")


def test_excel_formula_refused(tmp_path):
    rec = SieveResult(pd.DataFrame({"aperture_um": [0.0], "retained_g": [1.0]}),
                      {"sample": "=cmd|' /C calc'!A0"})
    with pytest.raises(InputError, match=r"metadata 'sample' starts with '=' and would be an "
                                         r"Excel formula"):
        write_sieve(rec, tmp_path / "s.xlsx")


def test_unit_of_wrong_dimension(tmp_path):
    with pytest.raises(InputError, match=r"units\['force'\].*'mm' is a length unit"):
        write_actuator(_act(), tmp_path / "a.csv", units={"force": "mm"})


def test_ae_writer_errors(tmp_path):
    with pytest.raises(InputError, match=r"write_ae: the stream has no traces"):
        write_ae(AEHits(Stream(), {}), tmp_path / "e.mseed")
    from labdata.io.miniseed import write_ae as write_ae_fmt
    with pytest.raises(InputError, match=r"PICKLE is not written"):
        write_ae_fmt(AEHits(Stream(), {}), tmp_path / "e.pickle", format="PICKLE")


def test_sieve_suffix(tmp_path):
    rec = SieveResult(pd.DataFrame({"aperture_um": [0.0], "retained_g": [1.0]}), {})
    with pytest.raises(InputError, match=r"write_sieve: cannot write .*suffix '\.xls' not in "
                                         r"\.csv, \.txt, \.xlsx"):
        write_sieve(rec, tmp_path / "s.xls")
