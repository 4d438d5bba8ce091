"""Virtual-lab drill-off and sieve generators: plan, physics of the effects, determinism."""
import numpy as np
import pytest

from labdata import jsonio
from labdata.errors import InputError
from labdata.nomenclature import ASTM_D6913_SIEVES_UM, DRILLOFF_COLUMNS
from labdata.units import G0
from labdata.virtuallab import cuttings as vc
from labdata.virtuallab import drilloff as vd


def _by(runs, comp):
    return sorted((r for r in runs if r["compliance"] == comp), key=lambda r: r["wob_kN"])


def test_plan_is_the_thesis_matrix():
    runs = vd.plan_lab_runs("thesis")
    assert len(runs) == 15
    assert {r["compliance"] for r in runs} == {"rigid", "medium", "strong"}
    masses = sorted({r["wob_kg"] for r in runs})
    assert masses[0] == 220.20 and masses[-1] == 515.65 and len(masses) == 5
    # evenly spaced intermediate masses (DOMAIN.md gives only the ends)
    assert np.allclose(np.diff(masses), (515.65 - 220.20) / 4, atol=0.01)
    for r in runs:
        assert r["wob_kN"] == pytest.approx(r["wob_kg"] * G0 / 1e3)
        assert 40.0 <= r["ucs_mpa"] <= 46.0
        assert r["bit_diameter_mm"] == 35.0 and r["cutters"] == 2 and r["rated_rpm"] == 300
        assert r["rpm"] < 300.0  # the rotary speed sags under load
    assert len(vd.plan_lab_runs("small")) == 3
    with pytest.raises(InputError, match="size: expected 'thesis' or 'small'"):
        vd.plan_lab_runs("huge")


def test_compliance_effects_follow_the_thesis():
    """Strong gives the highest ROP at the top WOB; the gain of medium crosses rigid's low."""
    top = vd.LAB_WOB_KG[-1] * G0 / 1e3
    lo, hi = vd.LAB_WOB_KG[0] * G0 / 1e3, top
    x = lambda w: (w - lo) / (hi - lo)  # noqa: E731
    g = {c: float(vd.compliance_gain(c, x(top))) for c in ("rigid", "medium", "strong")}
    assert g["strong"] > g["medium"] > g["rigid"]
    w1, w2 = (vd.LAB_WOB_KG[i] * G0 / 1e3 for i in (0, 1))
    low_diff = vd.compliance_gain("medium", x(w1)) - vd.compliance_gain("rigid", x(w1))
    next_diff = vd.compliance_gain("medium", x(w2)) - vd.compliance_gain("rigid", x(w2))
    assert low_diff < 0 < next_diff  # they cross between the first two steps


def test_depth_of_cut_law_threshold_and_founder():
    k = 78.0 / (43.0 * 17.5)
    d = vd.depth_of_cut_mm([1.0, 3.0, 4.3, 5.3], 43.0, 17.5, 78.0, 1.2, 4.3)
    assert d[0] == 0.0
    assert d[1] == pytest.approx(k * 1.8)
    assert d[2] == pytest.approx(k * 3.1)
    assert d[3] == pytest.approx(k * 3.1 + 0.25 * k * 1.0)


def test_generator_records_and_truth(rng):
    runs = vd.plan_lab_runs("small")
    out = vd.generate_drilloff_campaign(runs, rng)
    assert len(out) == 3
    for (rec, truth), run in zip(out, runs):
        assert set(rec.data.columns) <= set(DRILLOFF_COLUMNS)
        assert {"time_s", "depth_mm", "wob_kN", "rpm", "torque_Nm", "vibration_mm"} <= set(
            rec.data.columns)
        assert rec.meta["run"] == run["run"] == truth["run"]
        assert rec.meta["bit_diameter_mm"] == 35.0
        drilled = rec.data["depth_mm"].iloc[-1] - rec.data["depth_mm"].iloc[0]
        assert drilled == pytest.approx(15.0, abs=0.5)  # "about 15 mm per run"
        assert truth["rop_m_per_h"] == pytest.approx(run["rop_m_per_h"], rel=0.01)
        jsonio.dumps(truth)  # the truth is JSON-able
        assert rec.data["rpm"].isna().sum() < 0.02 * len(rec.data)


def test_deterministic_for_a_seed():
    runs = vd.plan_lab_runs("small")
    a = vd.generate_drilloff_campaign(runs, np.random.default_rng(5))
    b = vd.generate_drilloff_campaign(runs, np.random.default_rng(5))
    for (ra, ta), (rb, tb) in zip(a, b):
        assert ra.data.equals(rb.data) and ta == tb


def _truth(effects, runs=None, seed=1):
    runs = runs or vd.plan_lab_runs("thesis")
    return [t for _, t in vd.generate_drilloff_campaign(runs, np.random.default_rng(seed),
                                                        frozenset(effects))]


def test_effects_change_the_truth_as_documented():
    runs = vd.plan_lab_runs("thesis")
    base = _truth((), runs)
    hold = _truth({"bhp_holddown"}, runs)
    for b, h in zip(base, hold):  # factor 1/(1 + 200/400)
        assert h["rop_steady_m_per_h" if "rop_steady_m_per_h" in h else "rop_m_per_h"] \
            == pytest.approx(b["rop_m_per_h"] / 1.5, rel=0.01)
    sag = _truth({"rpm_sag"}, runs)
    assert all(s["rpm"] < b["rpm"] for s, b in zip(sag, base))
    wear = _truth({"bit_wear"}, runs)
    ratio = [w["rop_m_per_h"] / b["rop_m_per_h"] for w, b in zip(wear, base)]
    assert ratio[0] == pytest.approx(1.0, abs=0.01) and ratio[-1] < ratio[5] < 0.9
    closed = _truth({"spring_closure"}, runs)
    strong_top = [t for t in closed if t["compliance"] == "strong"][-1]
    assert strong_top["steps"][0]["compliance_gain"] == pytest.approx(1.0, abs=1e-3)
    assert strong_top["vib_amplitude_mm"] < 1e-6


def test_unknown_effect_is_refused(rng):
    with pytest.raises(InputError, match="unknown drill-off effect"):
        vd.generate_drilloff_campaign(vd.plan_lab_runs("small"), rng, {"tornado"})
    with pytest.raises(InputError, match="unknown sieve effect"):
        vc.generate_sieve_campaign(vd.plan_lab_runs("small"), rng, {"tornado"})


def test_field_logs_have_several_steps(rng):
    (rec, truth), = vd.generate_drilloff_campaign(vd.plan_field_runs("small"), rng)
    assert len(truth["steps"]) == 5
    assert rec.meta["torque_location"] == "surface"
    # surface torque includes the string: larger than the bit torque of the truth
    first = truth["steps"][0]
    sel = (rec.data["time_s"] > first["t_start_s"] + 100) & (rec.data["time_s"] < first["t_end_s"])
    assert rec.data["torque_Nm"][sel].mean() == pytest.approx(
        first["torque_Nm"] + truth["string_torque_Nm"], rel=0.03)


def test_sieve_generator_physics(rng):
    runs = vd.plan_lab_runs("thesis")
    out = vc.generate_sieve_campaign(runs, rng)
    assert len(out) == 15
    for rec, truth in out:
        a = rec.data["aperture_um"].to_numpy()
        assert tuple(a[:-1]) == ASTM_D6913_SIEVES_UM and a[-1] == 0
        loss = 1 - rec.data["retained_g"].sum() / rec.meta["dry_mass_g"]
        assert 0.0 < loss < 0.03
        assert truth["d50_um"] == pytest.approx(truth["x0_um"] * np.log(2) ** (1 / truth["n"]))
    for comp in ("rigid", "medium", "strong"):
        d50 = [t["d50_um"] for _, t in out if t["compliance"] == comp]
        assert d50[-1] > d50[0]  # cuttings grow with WOB
    top = {t["compliance"]: t["x0_um"] for _, t in out if t["wob_kg"] > 515}
    assert top["strong"] > top["rigid"]


def test_poor_cleaning_regrinds_coarse_cuttings(rng):
    runs = vd.plan_lab_runs("small")
    base = vc.generate_sieve_campaign(runs, np.random.default_rng(3))
    poor = vc.generate_sieve_campaign(runs, np.random.default_rng(3), {"poor_cleaning"})
    for (_, tb), (_, tp) in zip(base, poor):
        fb, fp = np.array(tb["true_fractions"]), np.array(tp["true_fractions"])
        # > 590 um: 35 % reground (the fine mode puts back a trace above 590 um)
        assert fp[:4].sum() == pytest.approx(0.65 * fb[:4].sum(), rel=1e-3)
        assert fp[-1] > fb[-1]
