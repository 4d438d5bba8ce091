"""The example scripts run as a user would run them (on the session's small campaign).

They are run in this process (``runpy``) to save an interpreter start and the imports
per script; each is loaded from its file and its ``main(argv)`` called with the
arguments a user would type.
"""
import runpy
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[2] / "examples").glob("*.py"))


def test_there_are_examples():
    assert len(EXAMPLES) >= 3
    for script in EXAMPLES:
        text = script.read_text(encoding="utf-8")
        assert 'if __name__ == "__main__":' in text and "Usage::" in text, script.name


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_example_runs(script, small_campaign, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    main = runpy.run_path(str(script))["main"]
    args = [str(small_campaign), str(tmp_path / "out")]
    if script.name == "04_dem_vs_lab.py":
        from importlib import resources
        if not resources.files("dem").joinpath("data/lab_sweep.csv").is_file():
            # before the cached sweep is shipped: the same columns, synthetic values
            from .synthetic_dem import write_sweep
            args.append(str(write_sweep(tmp_path / "sweep.csv")))
    assert main(args) == 0
    out = capsys.readouterr().out
    assert len(out.splitlines()) >= 5, out
