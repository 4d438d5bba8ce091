"""Text metadata keys: a key whose value is text and whose suffix is not a unit is an
extra key, kept as text; a number under a quantity's key with a bad unit is refused."""
import io

import pytest

from labdata.errors import FormatError, UnitError
from labdata.io import read_actuator, read_drilloff

TABLE = "time_s,displacement_mm,force_kN\n0,0,1\n0.01,0.1,1.1\n0.02,0.2,1.2\n"


def test_text_key_with_a_non_unit_suffix_is_kept_as_text():
    rec = read_actuator(io.StringIO("# preload_note: preload is the band tension\n"
                                    "# preload_kn: 15\n# frequency_source: signal generator\n"
                                    + TABLE))
    assert rec.meta["preload_note"] == "preload is the band tension"
    assert rec.meta["frequency_source"] == "signal generator"
    assert rec.meta["preload_kn"] == 15.0
    assert rec.provenance["meta_map"]["preload_note"] == "preload_note"


def test_text_key_on_a_drilloff_log():
    rec = read_drilloff(io.StringIO("# wob_note: dead weight on the hanger\n# rated_rpm: 300\n"
                                    "time_s,depth_mm,wob_kN\n" +
                                    "".join(f"{i * 0.1},{i * 0.01},{2.0}\n" for i in range(30))))
    assert rec.meta["wob_note"] == "dead weight on the hanger"


@pytest.mark.parametrize("line", ["# preload_lbs: 12", "# preload_lbs: 12 lb",
                                  "# preload_lbs: -3.5e2 N", "# preload_lbs: nan"])
def test_number_under_a_bad_unit_is_still_refused(line):
    with pytest.raises(UnitError, match=r"line 1: metadata 'preload_lbs': unknown unit 'lbs'"):
        read_actuator(io.StringIO(line + "\n" + TABLE))


def test_text_under_a_real_unit_is_refused():
    """preload_kn names a unit: its value must be a number."""
    with pytest.raises(FormatError, match=r"line 1: metadata 'preload_kn' must be a number "
                                          r".*got 'band tension'"):
        read_actuator(io.StringIO("# preload_kn: band tension\n" + TABLE))
