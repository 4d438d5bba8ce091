"""TOML configs, the cut/sweep CLI handlers, and the resumable sweep (local and Dask)."""
import argparse
import json

import pytest

from dem.cutting import sweep as sweep_mod
from dem.cutting.config import PSI_PA, parse_run_config, parse_sweep_config
from dem.cutting_cli import register_cutting
from dem.errors import DemError

TINY = """
[specimen]
layer_mm = 3.0
cutter_width_mm = 13.0
[cutter]
length_mm = 2.0
[run]
speed_m_s = 8.0
distance_mm = 0.6
depth_mm = 0.5
sample_steps = 50
"""

TINY_SWEEP = """
[sweep]
wob_kN = [40.0]
pressure_psi = [0.0, 500.0]
tools = ["rigid"]
[base.specimen]
layer_mm = 3.0
[base.run]
speed_m_s = 8.0
distance_mm = 0.6
[base.tool]
layout = "field"
mass_kg = 1.0
"""


def _parser():
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers()
    register_cutting(sub)
    return ap


def test_run_config_units_and_defaults():
    cfg = parse_run_config(TINY + "pressure_psi = 1000.0\n", "tiny.toml")
    assert cfg["run"]["pressure_MPa"] == pytest.approx(1000 * PSI_PA / 1e6)
    assert cfg["cutter"]["back_rake_deg"] == 20.0 and cfg["tool"] is None
    sw = parse_sweep_config("", "s.toml")
    assert (len(sw["wob_kN"]), len(sw["pressure_psi"]), len(sw["tools"])) == (6, 5, 2)
    assert len(sweep_mod.expand(sw)) == 60


@pytest.mark.parametrize("text, match", [
    ("[run]\ndepth_m = 1.0\n", r"unknown key 'depth_m'"),
    ("[rock]\nx = 1\n", r"unknown table \[rock\]"),
    ("[run]\ndepth_mm = 'deep'\n", "must be a number"),
    ("[run]\nspeed_m_s = 1.0\n", "depth_mm is required"),
    ("[run]\ndepth_mm = 1.0\n[tool]\nkind = 'rigid'\n", "exclude each other"),
    ("[run\n", "not valid TOML"),
])
def test_run_config_errors_name_the_key_and_file(text, match):
    with pytest.raises(DemError, match=match) as e:
        parse_run_config(text, "bad.toml")
    assert "bad.toml" in str(e.value)


def test_sweep_config_errors():
    with pytest.raises(DemError, match=r"tools: \['stiff'\]"):
        parse_sweep_config("[sweep]\ntools = ['stiff']\n", "s.toml")
    with pytest.raises(DemError, match="unknown key 'wob'"):
        parse_sweep_config("[sweep]\nwob = [1]\n", "s.toml")


def test_cut_cli_json(tmp_path, capsys):
    p = tmp_path / "run.toml"
    p.write_text(TINY)
    args = _parser().parse_args(["cut", "--config", str(p), "--json"])
    assert args.func(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["tool"] == "fixed_depth" and out["doc_max_m"] == pytest.approx(0.5e-3)
    assert out["width_m"] == pytest.approx(0.013) and out["config"]["run"]["depth_mm"] == 0.5
    with pytest.raises(DemError, match="config file not found"):
        args = _parser().parse_args(["cut", "--config", str(tmp_path / "none.toml")])
        args.func(args)


def test_sweep_resumes_from_cache_and_runs_on_dask(tmp_path, monkeypatch):
    sw = parse_sweep_config(TINY_SWEEP, "s.toml")
    t1 = sweep_mod.run_sweep(sw, tmp_path / "c", workers=1, progress=False)
    assert len(t1) == 2 and set(t1["pressure_Pa"].round()) == {0.0, round(500 * PSI_PA)}
    assert t1["wob_N"].iloc[0] == pytest.approx(40e3 / 28)       # field bit: 28 cutters
    assert len(list((tmp_path / "c").glob("*.npz"))) == 2

    def boom(cfg):
        raise AssertionError("a cached run was recomputed")
    monkeypatch.setattr(sweep_mod, "run_one", boom)
    t2 = sweep_mod.run_sweep(sw, tmp_path / "c", workers=1, progress=False)
    assert t2["key"].tolist() == t1["key"].tolist()
    monkeypatch.undo()

    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        t3 = sweep_mod.run_sweep(sw, tmp_path / "d", scheduler=client, progress=False)
    # same inputs, same deterministic results on the cluster
    assert t3["key"].tolist() == t1["key"].tolist()
    assert t3["doc_mean_m"].tolist() == pytest.approx(t1["doc_mean_m"].tolist(), rel=1e-12)
