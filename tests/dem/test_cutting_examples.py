"""The example configurations under examples/dem parse, expand and run (briefly)."""
from pathlib import Path

import pytest

from dem.cutting.build import build_run
from dem.cutting.config import PSI_PA, parse_run_config, parse_sweep_config
from dem.cutting.outputs import summarize
from dem.cutting.sweep import expand, run_labels
from dem.cutting.tool import G_M_S2

EX = Path(__file__).resolve().parents[2] / "examples" / "dem"


def _text(name):
    return (EX / name).read_text(encoding="utf-8")


@pytest.mark.parametrize("name, kind", [("cut_rigid.toml", "rigid"), ("cut_pvard.toml", "pvard")])
def test_cut_examples_parse_and_run(name, kind):
    cfg = parse_run_config(_text(name), name)
    assert cfg["tool"]["kind"] == kind and cfg["tool"]["layout"] == "lab"
    assert cfg["tool"]["wob_kN"] == pytest.approx(330.2 * G_M_S2 / 1e3, rel=1e-4)
    # a very short run on a thin layer: the example's settings otherwise
    cfg["specimen"]["layer_mm"] = 3.0
    run, _, mat = build_run(cfg)
    assert run.tool.wob_N == pytest.approx(cfg["tool"]["wob_kN"] * 1e3 / 2)
    assert run.tool.mass_kg == pytest.approx(run.tool.wob_N / G_M_S2)     # M = W / g default
    res = run.run(4e-3, max_steps=20000)
    row = summarize(res, rpm=cfg["output"]["rpm"], layout="lab", porosity=mat.porosity)
    row.update(run_labels(cfg, run))
    assert row["tool"] == kind and row["bit_wob_kN"] == cfg["tool"]["wob_kN"]
    assert res.info["steps"] == 20000


def test_sweep_examples_expand_to_their_matrices():
    field = parse_sweep_config(_text("sweep_field.toml"), "sweep_field.toml")
    runs = expand(field)
    assert len(runs) == 60                                  # 6 WOB x 5 BHP x 2 tools
    assert {r["tool"]["layout"] for r in runs} == {"field"}
    assert {r["output"]["rpm"] for r in runs} == {80.0}
    assert {round(r["run"]["pressure_MPa"] * 1e6 / PSI_PA) for r in runs} == {0, 100, 200, 500,
                                                                               1000}
    pv = [r["tool"] for r in runs if r["tool"]["kind"] == "pvard"]
    assert {(t["stiffness_kN_per_mm"], t["damping_N_s_per_m"]) for t in pv} == {(1.5, 3000.0)}
    lab = parse_sweep_config(_text("sweep_lab.toml"), "sweep_lab.toml")
    runs = expand(lab)
    assert len(runs) == 5 * 3 * 3
    assert {r["tool"]["name"] for r in runs} == {"rigid", "medium", "strong"}
    assert min(r["tool"]["wob_kN"] for r in runs) == pytest.approx(220.20 * G_M_S2 / 1e3)
    strong = [r["tool"] for r in runs if r["tool"]["name"] == "strong"]
    # the thesis's lab tool: K_y = 2e6 N/m, C_y = 2e3 N s/m
    assert {(t["stiffness_kN_per_mm"] * 1e6, t["damping_N_s_per_m"]) for t in strong} == {
        (2e6, 2e3)}
