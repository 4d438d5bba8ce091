"""Property tests: random metadata survive every writer/reader pair."""
import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from labdata.io import (read_actuator, read_drilloff, read_sieve, write_actuator,
                        write_drilloff, write_sieve)
from labdata.records import ActuatorRecord, DrillOffLog, SieveResult

# keys that are no bitrock quantity (those are converted, tested elsewhere)
KEYS = st.from_regex(r"[a-z][a-z0-9]{0,6}x_[a-z0-9]{1,5}", fullmatch=True)
TEXT = st.text(alphabet=st.characters(codec="utf-8", exclude_categories=["Cs", "Cc"]),
               max_size=12)
VALUES = st.one_of(st.none(), st.booleans(), st.integers(-10**12, 10**12),
                   st.floats(allow_nan=False, allow_infinity=False), TEXT)

T = np.array([0.0, 0.5, 1.0, 1.5])
CASES = {
    ".lvm": (ActuatorRecord, write_actuator, read_actuator,
             {"time_s": T, "displacement_mm": [0.0, 1, 0, -1], "force_kN": [1.0, 2, 1, 0]}),
    ".tdms": (ActuatorRecord, write_actuator, read_actuator,
              {"time_s": T, "displacement_mm": [0.0, 1, 0, -1], "force_kN": [1.0, 2, 1, 0]}),
    ".las": (DrillOffLog, write_drilloff, read_drilloff,
             {"time_s": T, "depth_mm": [0.0, 1, 2, 3], "wob_kN": [1.0, 1, 1, 1]}),
    ".xlsx": (SieveResult, write_sieve, read_sieve,
              {"aperture_um": [850.0, 75, 0], "retained_g": [1.0, 2, 3]}),
}


@pytest.mark.parametrize("suffix", list(CASES))
@settings(max_examples=15, deadline=None, phases=[Phase.explicit, Phase.reuse, Phase.generate],
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(meta=st.dictionaries(KEYS, VALUES, max_size=5))
def test_metadata_round_trip(tmp_path, suffix, meta):
    cls, write, read, cols = CASES[suffix]
    if suffix == ".xlsx":  # a cell starting with '=' would be a formula: refused on writing
        # ... 16 digits of the largest floats overflow to inf; an empty text is an empty cell
        meta = {k: v for k, v in meta.items()
                if not (isinstance(v, str) and (v.startswith("=") or v == ""))
                and not (isinstance(v, float) and abs(v) > 1e307)}
    df = pd.DataFrame(cols)
    back = read(write(cls(df, dict(meta)), tmp_path / f"r{suffix}"), qc=False)
    derived = back.provenance.get("from_format", [])  # e.g. sample_rate_hz from Delta_X
    got = {k: v for k, v in back.meta.items() if k not in derived}
    if suffix == ".xlsx":
        # openpyxl writes numbers with 16 significant digits ("%.16g"), not 17
        meta = {k: pytest.approx(v, rel=5e-16) if isinstance(v, float) else v
                for k, v in meta.items()}
    assert got == meta
    pd.testing.assert_frame_equal(back.data, df, check_exact=suffix != ".xlsx", rtol=5e-16)
