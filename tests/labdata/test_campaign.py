"""Campaign loading: mixed good and bad files, the index, strict mode, and a virtual-lab
campaign read back against its manifest."""
import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from obspy import Stream, Trace, UTCDateTime

from labdata.campaign import INDEX_COLUMNS, load_campaign
from labdata.errors import FormatError, InputError
from labdata.io import write_actuator, write_ae, write_sieve
from labdata.records import ActuatorRecord, AEHits, SieveResult

DATA = Path(__file__).resolve().parents[1] / "data"


@pytest.fixture
def mixed(tmp_path, rng):
    for name in ("actuator_good.csv", "drilloff_good.csv", "drilloff_time.las",
                 "sieve_good.csv", "sieve_mass_loss.csv", "labview_comma_2seg.lvm",
                 "actuator_truncated.csv", "garbage.csv", "drilloff_depth_notime.las",
                 "notes.md"):
        shutil.copy(DATA / name, tmp_path / name)
    sub = tmp_path / "native" / "deep"
    sub.mkdir(parents=True)
    t = np.arange(2000) / 1000.0
    write_actuator(ActuatorRecord(pd.DataFrame({
        "time_s": t, "displacement_mm": np.sin(2 * np.pi * 7 * t),
        "force_kN": 5 + np.sin(2 * np.pi * 7 * t)}), {"sample_rate_hz": 1000.0,
                                                       "frequency_hz": 7.0, "run": "A1"}),
        sub / "a1.tdms")
    write_sieve(SieveResult(pd.DataFrame({"aperture_um": [850.0, 0.0], "retained_g": [1.0, 1.0]}),
                            {"sample": "xs", "dry_mass_g": 2.0}), sub / "s.xlsx")
    trs = [Trace(rng.normal(0, 0.01, 64), header={"network": "AE", "station": f"S{c}",
                                                  "channel": "HHZ", "sampling_rate": 10e6,
                                                  "starttime": UTCDateTime(2026, 1, 1)})
           for c in (1, 2, 3, 4)]
    write_ae(AEHits(Stream(trs), {"gain_db": 20.0, "run": "run-03"}), sub / "run-03.mseed")
    (tmp_path / "manifest.json").write_text(json.dumps({"files": []}))
    return tmp_path


def test_mixed_folder(mixed):
    camp = load_campaign(mixed)
    idx = camp.index
    assert list(idx.columns) == list(INDEX_COLUMNS)
    # a depth-indexed LAS log without time is a drill-off record (an MWD field log)
    assert len(camp) == len(idx) == 10
    assert sorted(idx["kind"]) == ["actuator", "actuator", "actuator", "ae", "drilloff",
                                   "drilloff", "drilloff", "sieve", "sieve", "sieve"]
    failed = {Path(p).name: msg for p, msg in camp.failures}
    assert set(failed) == {"actuator_truncated.csv", "garbage.csv"}
    assert "line 410" in failed["actuator_truncated.csv"]
    assert "binary data" in failed["garbage.csv"]
    assert idx.set_index("file").loc["drilloff_depth_notime.las", "rows"] == 8
    skipped = {Path(p).name for p in camp.skipped}
    assert skipped == {"manifest.json", "run-03.mseed.json", "notes.md"}
    row = idx.set_index("file").loc["sieve_mass_loss.csv"]
    assert row["n_qc_errors"] == 1 and row["qc_codes"] == "sieve_mass_loss" and not row["ok"]
    row = idx.set_index("file").loc["native/deep/a1.tdms"]
    assert row["name"] == "A1" and row["format"] == "tdms" and row["rows"] == 2000
    assert row["frequency_hz"] == 7.0
    ae = idx[idx["kind"] == "ae"].iloc[0]
    assert ae["rows"] == 4 and ae["gain_db"] == 20.0 and ae["name"] == "run-03"
    assert [r.kind for r in camp.by_kind("sieve")] == ["sieve"] * 3


def test_strict_raises_first_failure(mixed):
    with pytest.raises(FormatError, match=r"actuator_truncated\.csv, line 410"):
        load_campaign(mixed, strict=True)


def test_not_a_folder(tmp_path):
    with pytest.raises(InputError, match=r"is not a folder"):
        load_campaign(tmp_path / "nope")


def test_virtual_lab_campaign_round_trip(tmp_path):
    """Files written by the virtual lab (through labdata.io writers, in lab units) load
    back with the manifest's metadata and channels."""
    vl = pytest.importorskip("labdata.virtuallab")
    try:
        manifest = vl.generate_campaign(tmp_path, seed=5, size="small",
                                        kinds=("actuator", "drilloff", "sieve"))
    except vl.GeneratorMissingError as exc:  # a generator not written yet
        pytest.skip(str(exc))
    camp = load_campaign(tmp_path)
    assert camp.failures == []
    by_file = {r["file"]: rec for r, rec in zip(camp.index.to_dict("records"), camp.records)}
    for entry in manifest["files"]:
        rec = by_file[entry["path"]]
        assert rec.kind == entry["kind"]
        assert rec.provenance["sha256"] == entry["sha256"]
        for key, value in entry["meta"].items():
            got = rec.meta[key]
            if isinstance(value, float):
                assert got == pytest.approx(value, rel=1e-12, abs=1e-15), key
            else:
                assert got == value, key
        assert list(rec.data.columns) == entry["channels"]
        if "rows" in entry:
            assert len(rec.data) == entry["rows"]


def test_unexpected_loader_error_is_collected_or_raised(mixed, monkeypatch):
    import labdata.campaign as campaign

    def broken(path, qc=True):
        raise TypeError("boom")
    monkeypatch.setattr(campaign, "load", broken)
    camp = load_campaign(mixed)
    assert camp.records == [] and len(camp.failures) == 12  # 9 good + 3 bad files
    assert all("unexpected TypeError in the loader: boom" in m for _, m in camp.failures)
    with pytest.raises(TypeError, match=r"boom"):
        load_campaign(mixed, strict=True)
