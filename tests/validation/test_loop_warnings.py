"""Library warnings become the loop's own messages; none reaches the terminal.

A formula with two identical columns (x2 = x) makes statsmodels warn
``SingularMatrixWarning: The design matrix is rank-deficient``: the loop must run
under ``warnings.simplefilter("error")`` (a raw warning would then raise), say what
the warning means in ``messages`` and print it as a note, not on stderr.
"""
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from reports.validation.loop import captured_warnings, loop_surface

REPO = Path(__file__).resolve().parents[2]


def _table(n=30, seed=0):
    rng = np.random.default_rng(seed)
    t = pd.DataFrame({"x": rng.normal(size=n)})
    t["x2"] = t["x"]
    t["y"] = 2.0 * t["x"] + rng.normal(0.0, 0.3, n)
    return t


def test_rank_deficient_design_becomes_a_message():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = loop_surface(_table(), "y", rhs="x + x2")
    assert any("rank-deficient" in m and "not identified" in m for m in res.messages)
    assert "note: loop: a design matrix was rank-deficient" in res.summary()
    assert res.to_dict()["messages"] == res.messages


def test_captured_warnings_translates_and_deduplicates():
    msgs = []
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with captured_warnings(msgs, "here"):
            for _ in range(3):
                np.log(np.zeros(1))  # RuntimeWarning: divide by zero
            warnings.warn("something odd", UserWarning)
    assert len(msgs) == 2
    assert msgs[0].startswith("here: a numerical overflow or an undefined value")
    assert "the library warned" in msgs[1] and "something odd" in msgs[1]


def test_cli_prints_notes_not_warnings(tmp_path):
    _table().to_csv(tmp_path / "t.csv", index=False)
    out = subprocess.run([sys.executable, "-m", "reports.cli", "loop", str(tmp_path / "t.csv"),
                          "--target", "y", "--model", "x + x2"], capture_output=True,
                         text=True, cwd=REPO, env={"PYTHONPATH": str(REPO),
                                                   "PATH": "/usr/bin:/bin"}, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "Warning" not in out.stderr, out.stderr
    assert "note: loop: a design matrix was rank-deficient" in out.stdout
