"""TOML configs, the cut/sweep CLI handlers, and the resumable sweep (local and Dask)."""
import argparse
import json

import pytest

from dem.cutting import sweep as sweep_mod
from dem.cutting.config import PSI_PA, parse_run_config, parse_sweep_config
from dem.cutting_cli import register_cutting
from dem.errors import DemError
from reports.cli import main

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
    with pytest.raises(DemError, match=r"tools: 'stiff' is not 'rigid' or 'pvard' and has no "
                       r"\[tools.stiff\] table"):
        parse_sweep_config("[sweep]\ntools = ['stiff']\n", "s.toml")
    with pytest.raises(DemError, match=r"\[tools.soft\] is not in \[sweep\] tools"):
        parse_sweep_config("[tools.soft]\nkind = 'pvard'\n", "s.toml")
    with pytest.raises(DemError, match=r"\[tools.x\] kind='spring' must be 'rigid' or 'pvard'"):
        parse_sweep_config("[sweep]\ntools = ['x']\n[tools.x]\nkind = 'spring'\n", "s.toml")
    with pytest.raises(DemError, match=r"\[tools.m\] give both stiffness_kN_per_mm and "
                       "damping_N_s_per_m"):
        parse_sweep_config("[sweep]\ntools = ['m']\n[base.tool]\ndamper_json = 'k.json'\n"
                           "[tools.m]\nkind = 'pvard'\nstiffness_kN_per_mm = 1.0\n", "s.toml")
    with pytest.raises(DemError, match="wob_kN or wob_kg, not both"):
        parse_sweep_config("[sweep]\nwob_kN = [1.0]\nwob_kg = [100.0]\n", "s.toml")
    with pytest.raises(DemError, match=r"seeds: 1.5 is not an integer"):
        parse_sweep_config("[sweep]\nseeds = [1.5]\n", "s.toml")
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
                      dashboard_address=None) as cluster:
        with Client(cluster) as client:
            t3 = sweep_mod.run_sweep(sw, tmp_path / "d", scheduler=client, progress=False)
            assert client.status == "running"          # a given client is left open
        # by address: the sweep opens (and closes) its own client
        t4 = sweep_mod.run_sweep(sw, tmp_path / "e", scheduler=cluster.scheduler_address,
                                 progress=False)
    assert t4["doc_mean_m"].tolist() == pytest.approx(t1["doc_mean_m"].tolist(), rel=1e-12)
    # same inputs, same deterministic results on the cluster
    assert t3["key"].tolist() == t1["key"].tolist()
    assert t3["doc_mean_m"].tolist() == pytest.approx(t1["doc_mean_m"].tolist(), rel=1e-12)


def test_a_failed_run_is_named_and_the_rest_of_the_sweep_is_kept(tmp_path, monkeypatch,
                                                                  capsys):
    sw = parse_sweep_config(TINY_SWEEP, "s.toml")
    real = sweep_mod.run_one

    def flaky(cfg):
        if cfg["run"]["pressure_MPa"] > 0:
            raise DemError("free_surface: no particle under x = 0.01 m; the chain is broken")
        return real(cfg)
    monkeypatch.setattr(sweep_mod, "run_one", flaky)
    t = sweep_mod.run_sweep(sw, tmp_path / "c", workers=1, progress=False)
    assert len(t) == 2
    ok, bad = t[t["pressure_Pa"] == 0].iloc[0], t[t["pressure_Pa"] > 0].iloc[0]
    assert ok["error"] != ok["error"] and ok["doc_mean_m"] >= 0   # NaN: no error
    assert bad["error"].endswith("the chain is broken") and bad["doc_mean_m"] != bad["doc_mean_m"]
    (msg,) = t.attrs["failed"]
    assert "rigid, bit WOB 40.0 kN" in msg and "seed 0" in msg
    # the finished run is cached, the failed one is not (a later call retries it)
    assert len(list((tmp_path / "c").glob("*.json"))) == 1
    # the CLI lists the table, then names the failure and exits 2
    cfg = tmp_path / "s.toml"
    cfg.write_text(TINY_SWEEP)
    rc = main(["dem", "sweep", "--config", str(cfg), "--cache", str(tmp_path / "c"),
               "--workers", "1", "--no-progress"])
    cap = capsys.readouterr()
    assert rc == 2 and "1 of 2 runs failed" in cap.err and "chain is broken" in cap.err
    assert "rigid" in cap.out


def _damper_doc():
    # two spring records (1 and 3 washers in series) and two rubber records (2 and 4 rings
    # in parallel), per-ring K = 4.5 kN/mm and C = 0.1, 0.3 N s/mm by hand
    recs = [{"record": "s1", "element": "spring", "rings": 1, "harmonic_stiffness_kN_mm": 4.5,
             "harmonic_damping_Ns_mm": 0.01, "slope_stiffness_kN_mm": 4.0},
            {"record": "s3", "element": "spring", "rings": 3, "harmonic_stiffness_kN_mm": 1.5,
             "harmonic_damping_Ns_mm": 0.01, "slope_stiffness_kN_mm": 1.0},
            {"record": "r2", "element": "rubber", "rings": 2, "harmonic_stiffness_kN_mm": 9.0,
             "harmonic_damping_Ns_mm": 0.2, "slope_damping_Ns_mm": 0.4},
            {"record": "r4", "element": "rubber", "rings": 4, "harmonic_stiffness_kN_mm": 9.0,
             "harmonic_damping_Ns_mm": 1.2, "slope_damping_Ns_mm": 0.8}]
    return {"records": recs, "failures": [], "dependence": {}}


def test_tool_k_and_c_from_damper_results_by_hand():
    from dem.cutting.config import tool_from_damper
    r = tool_from_damper(_damper_doc(), spring_rings=30, rubber_rings=24)
    # springs in series: K_ring = n K_n = 4.5; 30 washers: 4.5 / 30 kN/mm
    assert r["spring_ring_stiffness_kN_per_mm"] == pytest.approx(4.5)
    assert r["stiffness_kN_per_mm"] == pytest.approx(0.15)
    # rubbers in parallel: C_ring = C_n / n = 0.1 and 0.3 N s/mm, mean 0.2; 24 rings: 4.8 N s/mm
    assert r["rubber_ring_damping_N_s_per_m"] == pytest.approx(200.0)
    assert r["damping_N_s_per_m"] == pytest.approx(4800.0)
    s = tool_from_damper(_damper_doc(), 10, 2, estimator="slope")
    assert s["stiffness_kN_per_mm"] == pytest.approx((4.0 + 3.0) / 2 / 10)
    assert s["damping_N_s_per_m"] == pytest.approx((0.2 + 0.2) / 2 * 2 * 1e3)


def test_damper_json_in_run_config_and_cli(tmp_path, capsys):
    from dem.cutting.config import apply_damper
    text = "[run]\ndistance_mm = 5.0\n[tool]\ndamper_json = 'k.json'\nspring_rings = 3\n"
    cfg = parse_run_config(text, "run.toml")
    assert cfg["tool"]["estimator"] == "harmonic" and cfg["tool"]["rubber_rings"] == 24
    out = apply_damper(cfg, _damper_doc(), "k.json")
    assert out["tool"]["stiffness_kN_per_mm"] == pytest.approx(1.5)
    assert out["tool"]["damping_N_s_per_m"] == pytest.approx(4800.0)
    assert cfg["tool"]["stiffness_kN_per_mm"] == 2.0          # the input is not modified
    from dem.cutting_cli import _resolve_tool
    (tmp_path / "k.json").write_text(json.dumps(_damper_doc()))
    t = _resolve_tool(cfg["tool"], tmp_path / "run.toml")    # relative to the config's folder
    assert t["stiffness_kN_per_mm"] == pytest.approx(1.5)
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(DemError, match=r"bad.json: not valid JSON"):
        _resolve_tool(dict(cfg["tool"], damper_json="bad.json"), tmp_path / "run.toml")
    with pytest.raises(DemError, match=r"run.toml: \[tool\] damper_json='none.json': .* not found"):
        _resolve_tool(dict(cfg["tool"], damper_json="none.json"), tmp_path / "run.toml")


@pytest.mark.parametrize("doc, kwargs, match", [
    ({"rows": []}, {}, "no 'records' list"),
    ({"records": [{"element": "spring", "rings": 1, "harmonic_stiffness_kN_mm": 1.0}]}, {},
     "no analysed 'rubber' records"),
    ({"records": [{"record": "s", "element": "spring", "rings": 0,
                   "harmonic_stiffness_kN_mm": 1.0}]}, {}, r"records\[0\] \(s\): rings=0"),
    ({"records": [{"record": "s", "element": "spring", "rings": 2,
                   "harmonic_stiffness_kN_mm": -1.0}]}, {}, "must be > 0"),
    ({"records": [{"record": "s", "element": "spring", "rings": 2}]}, {},
     "no 'harmonic_stiffness_kN_mm'"),
    ({"records": []}, {"estimator": "median"}, "estimator='median' must be one of"),
])
def test_damper_results_errors(doc, kwargs, match):
    from dem.cutting.config import tool_from_damper
    with pytest.raises(DemError, match=match) as e:
        tool_from_damper(doc, source="k.json", **kwargs)
    assert "k.json" in str(e.value)


@pytest.mark.parametrize("text, match", [
    ("[tool]\ndamper_json = 'k.json'\nstiffness_kN_per_mm = 1.0\n", "exclude each other"),
    ("[tool]\nspring_rings = 30\n", "spring_rings need damper_json"),
    ("[tool]\ndamper_json = 'k.json'\nestimator = 'best'\n", "estimator='best'"),
    ("[tool]\ndamper_json = 'k.json'\nrubber_rings = 0\n", "rubber_rings=0 must be >= 1"),
    ("[specimen]\nname = 3\n", "name must be a string"),
])
def test_damper_and_specimen_keys_errors(text, match):
    with pytest.raises(DemError, match=match) as e:
        parse_run_config("[run]\ndistance_mm = 5.0\n" + text, "bad.toml")
    assert "bad.toml" in str(e.value)


def test_named_tools_lab_masses_and_specimen_name():
    sw = parse_sweep_config("""
[sweep]
wob_kg = [220.20, 515.65]
pressure_psi = [0.0]
tools = ["rigid", "medium", "strong"]
seeds = [0, 1]
[base.specimen]
name = "graded_seed1"
[base.tool]
damping_N_s_per_m = 2000.0
[tools.medium]
kind = "pvard"
stiffness_kN_per_mm = 4.0
[tools.strong]
kind = "pvard"
stiffness_kN_per_mm = 2.0
""", "lab.toml")
    runs = sweep_mod.expand(sw)
    assert len(runs) == 3 * 2 * 2
    assert runs[0]["tool"]["wob_kN"] == pytest.approx(220.20 * 9.80665e-3)
    kinds = {(r["tool"]["name"], r["tool"]["kind"], r["tool"]["stiffness_kN_per_mm"],
              r["tool"]["damping_N_s_per_m"]) for r in runs}
    assert kinds == {("rigid", "rigid", 2.0, 2000.0), ("medium", "pvard", 4.0, 2000.0),
                     ("strong", "pvard", 2.0, 2000.0)}
    assert {r["specimen"]["name"] for r in runs} == {"graded_seed1"}
    assert parse_run_config("[run]\ndepth_mm = 1.0\n")["specimen"]["name"] == "ledgerwood_seed0"
    # different tools, different cache keys
    assert len({sweep_mod.run_key(r) for r in runs}) == len(runs)
