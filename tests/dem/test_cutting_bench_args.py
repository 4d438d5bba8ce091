"""The cutting study bench refuses bad set-ups before any DEM run, with a message
naming the option (``bench/dem_cutting_study.py``; run as a user runs it)."""
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench" / "dem_cutting_study.py"


@pytest.mark.parametrize("args, message", [
    (["--depths-mm", "0.3", "3.8"],
     "--depths-mm 3.8: deeper than the cutter face (3.76 mm high with --cutter-mm 4)"),
    (["--depths-mm", "5", "--cutter-mm", "5"],
     "--depths-mm 5: deeper than the cutter face (4.70 mm high with --cutter-mm 5)"),
    (["--steady-mm", "5", "2"], "--steady-mm 5 2: need 0 <= A < B"),
    (["--steady-mm", "-1", "2"], "--steady-mm -1 2: need 0 <= A < B"),
])
def test_bench_refuses_a_bad_setup(args, message):
    r = subprocess.run([sys.executable, str(BENCH), "scratch", *args],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode != 0
    assert message in r.stderr
    assert "Traceback" not in r.stderr
