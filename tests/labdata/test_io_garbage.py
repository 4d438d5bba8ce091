"""Fuzzing every reader: damaged input raises FormatError (or UnitError), never a bare
exception from a library."""
import io
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from labdata.errors import FormatError, UnitError
from labdata.io import read_actuator, read_drilloff, read_sieve

DATA = Path(__file__).resolve().parents[1] / "data"
GOOD = {"lvm": (DATA / "labview_comma_2seg.lvm").read_bytes(),
        "las": (DATA / "drilloff_time.las").read_bytes()}


def _damage(raw, cut, junk):
    return raw[:cut] + junk + raw[cut + len(junk):]


@pytest.mark.parametrize("kind, reader, suffix", [("lvm", read_actuator, ".lvm"),
                                                  ("las", read_drilloff, ".las")])
@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_damaged_text_formats(kind, reader, suffix, data):
    raw = GOOD[kind]
    cut = data.draw(st.integers(0, len(raw)))
    junk = data.draw(st.binary(max_size=30) | st.text(alphabet="\t\n .,:~-#0123456789ABCxyz",
                                                        max_size=30).map(str.encode))
    buf = io.BytesIO(_damage(raw, cut, junk) if data.draw(st.booleans()) else raw[:cut])
    buf.name = f"damaged{suffix}"
    try:
        reader(buf, qc=False)
    except (FormatError, UnitError):
        pass


def test_lvm_row_longer_than_its_channel_names_is_an_error_not_lost_data():
    # found by the fuzz test above: junk that turns the channel-name line into one name
    raw = GOOD["lvm"]
    buf = io.BytesIO(_damage(raw, 421, b"3808#x61.~B1\n"))
    buf.name = "damaged.lvm"
    with pytest.raises(FormatError, match=r"damaged\.lvm, line \d+: a row has more fields "
                                          r"than the 1 column name\(s\).*would be lost"):
        read_actuator(buf, qc=False)


@settings(max_examples=25, deadline=None)
@given(cut=st.integers(0, 4000), junk=st.binary(min_size=1, max_size=40))
def test_damaged_binary_formats(tmp_path_factory, cut, junk):
    import numpy as np
    import pandas as pd

    from labdata.io import write_actuator, write_sieve
    from labdata.records import ActuatorRecord, SieveResult
    d = tmp_path_factory.mktemp("bin")
    t = np.arange(200) / 100.0
    a = write_actuator(ActuatorRecord(pd.DataFrame({"time_s": t, "displacement_mm": t,
                                                    "force_kN": t}), {"sample_rate_hz": 100.0}),
                       d / "a.tdms")
    s = write_sieve(SieveResult(pd.DataFrame({"aperture_um": [1.0, 0.0],
                                              "retained_g": [1.0, 2.0]}), {}), d / "s.xlsx")
    for path, reader in ((a, read_actuator), (s, read_sieve)):
        raw = Path(path).read_bytes()
        bad = d / ("bad" + Path(path).suffix)
        bad.write_bytes(_damage(raw, min(cut, len(raw)), junk))
        try:
            reader(bad, qc=False)
        except (FormatError, UnitError):
            pass
