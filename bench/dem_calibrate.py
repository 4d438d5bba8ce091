"""Calibrate the Ledgerwood rock and reproduce Potyondy & Cundall's Lac du Bonnet granite.

Usage::

    python bench/dem_calibrate.py ledgerwood [--seeds 5] [--rate 1.0] [--write]
    python bench/dem_calibrate.py ldb [--seeds 5] [--size reduced|full] [--rate 1.0]
    python bench/dem_calibrate.py envelope [--rate 1.0]

``ledgerwood``: five specimens (25 mm x 50 mm, R_min 0.35 mm, ratio 1.8, ~1350 disks),
scaling-law calibration of ``E_c = Ē_c`` and ``σ̄c = τ̄c`` on the first two seeds to
UCS 55 MPa and E 40 GPa (DOMAIN.md §6), then a UCS test on all seeds with the
calibrated material and a quasi-static check (half rate) on seed 0. ``--write``
stores the material (``dem/data/ledgerwood_calibrated.json``, with target vs
achieved per seed) and the seed-0 specimen (``dem/data/ledgerwood_specimen_seed0.npz``).

``ldb``: Potyondy & Cundall (2004) PFC2D Lac du Bonnet micro-parameters, UCS tests
on specimens of the paper's 31.7 mm x 63.4 mm (``--size full``, ~4100 disks) or
half that (``reduced``, ~1000 disks), compared with E 70 GPa, nu 0.26, UCS 200 MPa.

``envelope``: with the shipped calibrated Ledgerwood material, seed 0: UCS and
biaxial tests at 5 and 10 MPa (Mohr-Coulomb cohesion and friction angle) and a
Brazilian test of a 23.7 mm disk carved from a 25 mm x 25 mm specimen.

Prints one row per seed and mean +- sd; the figures are the report.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dem.calibration import (biaxial_test, brazilian_test, calibrate,  # noqa: E402
                             quasi_static_check, seed_table, strength_envelope, ucs_test)
from dem.genesis import make_specimen  # noqa: E402
from dem.materials import (LAC_DU_BONNET_PUBLISHED, LEDGERWOOD_TARGETS,  # noqa: E402
                           lac_du_bonnet, ledgerwood)


def _specimens(material, seeds, width_m, height_m):
    out = []
    for seed in seeds:
        t = time.perf_counter()
        s = make_specimen(seed=seed, width_m=width_m, height_m=height_m,
                          r_min_m=material.r_min_m, radius_ratio=material.radius_ratio,
                          density_kg_m3=material.density_kg_m3,
                          contact_modulus_Pa=material.contact.modulus_Pa)
        print(f"  genesis seed {seed}: {s.n_particles} disks, {s.n_bonds} bonds, "
              f"porosity {s.porosity:.4f}, sigma0 {s.info['isotropic_stress_Pa'] / 1e6:.3f} MPa,"
              f" {s.info['floaters_grown']} floaters grown, {time.perf_counter() - t:.1f} s",
              flush=True)
        out.append(s)
    return out


def _summary(table, targets):
    rows = []
    for col, key, scale in (("ucs_MPa", "ucs_Pa", 1e6),
                            ("youngs_modulus_GPa", "youngs_modulus_Pa", 1e9),
                            ("poisson_ratio", "poisson_ratio", 1.0)):
        mean, sd = float(table[col].mean()), float(table[col].std(ddof=1))
        tgt = targets.get(key)
        tgt = tgt / scale if tgt is not None else None
        # None, not NaN, where there is no target: the material JSON stays strict JSON
        rows.append({"quantity": col, "target": tgt, "mean": mean, "sd": sd,
                     "error": mean / tgt - 1 if tgt is not None else None})
    return rows


def _print_summary(rows):
    print(f"  {'quantity':<20}{'target':>10}{'mean':>10}{'sd':>9}{'error':>9}")
    for r in rows:
        tgt = f"{r['target']:>10.3f}" if r["target"] is not None else f"{'-':>10}"
        err = f"{r['error']:>+9.1%}" if r["error"] is not None else f"{'-':>9}"
        print(f"  {r['quantity']:<20}{tgt}{r['mean']:>10.3f}{r['sd']:>9.3f}{err}")


def run_ledgerwood(seeds, rate, write, n_cal=2):
    print(f"Ledgerwood calibration: seeds {seeds}, strain rate {rate} 1/s", flush=True)
    base = ledgerwood()
    specs = _specimens(base, seeds, 25e-3, 50e-3)
    t = time.perf_counter()
    cal = calibrate(base, specs[:n_cal], targets=LEDGERWOOD_TARGETS, tolerance=0.03,
                    max_iter=5, strain_rate_per_s=rate)
    print(f"  calibration ({n_cal} seeds, {time.perf_counter() - t:.0f} s):")
    print(cal.history.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    m = cal.material
    print(f"  calibrated: E_c = Ebar_c = {m.contact.modulus_Pa / 1e9:.3f} GPa, "
          f"sigma_c = tau_c = {m.bond.tensile_strength_Pa / 1e6:.3f} MPa")
    t = time.perf_counter()
    results = [ucs_test(s, m, strain_rate_per_s=rate) for s in specs]
    table = seed_table(results)
    print(f"  verification on {len(seeds)} seeds ({time.perf_counter() - t:.0f} s):")
    print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    rows = _summary(table, LEDGERWOOD_TARGETS)
    _print_summary(rows)
    qs = quasi_static_check(specs[0], m, strain_rate_per_s=rate)
    print(f"  quasi-static check, seed {seeds[0]}, rate {rate} -> {rate / 2} 1/s: "
          f"UCS {qs['ucs_change']:+.2%}, E {qs['modulus_change']:+.2%}")
    achieved = {"per_seed": json.loads(table.to_json(orient="records")), "summary": rows,
                "quasi_static": {"ucs_change": qs["ucs_change"],
                                 "modulus_change": qs["modulus_change"],
                                 "rates_per_s": [rate, rate / 2]},
                "specimen": {"width_m": 25e-3, "height_m": 50e-3,
                             "n_particles": [s.n_particles for s in specs],
                             "sha256": [s.sha256 for s in specs]}}
    m = m.replace(name="ledgerwood_calibrated", achieved=achieved,
                  provenance={**m.provenance, "script": "bench/dem_calibrate.py",
                              "calibration_seeds": list(seeds[:n_cal]),
                              "history": json.loads(cal.history.to_json(orient="records")),
                              "strain_rate_per_s": rate,
                              "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())})
    if write:
        data = ROOT / "dem" / "data"
        data.mkdir(exist_ok=True)
        (data / "ledgerwood_calibrated.json").write_text(m.to_json() + "\n")
        specs[0].to_npz(data / "ledgerwood_specimen_seed0.npz")
        print(f"  wrote {data / 'ledgerwood_calibrated.json'} and the seed-0 specimen")
    return m, table


def run_ldb(seeds, rate, size):
    w, h = (31.7e-3, 63.4e-3) if size == "full" else (15.85e-3, 31.7e-3)
    print(f"Lac du Bonnet (P&C 2004 PFC2D), {w * 1e3:.2f} x {h * 1e3:.1f} mm, seeds {seeds}, "
          f"rate {rate} 1/s", flush=True)
    m = lac_du_bonnet()
    specs = _specimens(m, seeds, w, h)
    t = time.perf_counter()
    results = []
    for s in specs:
        r = ucs_test(s, m, strain_rate_per_s=rate)
        results.append(r)
        print(f"  seed {s.seed}: UCS {r.peak_stress_Pa / 1e6:.1f} MPa, "
              f"E {r.youngs_modulus_Pa / 1e9:.1f} GPa, nu {r.poisson_ratio:.3f}, "
              f"{r.info['wall_time_s']:.0f} s", flush=True)
    table = seed_table(results)
    print(f"  {len(seeds)} UCS tests ({time.perf_counter() - t:.0f} s):")
    print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    rows = _summary(table, LAC_DU_BONNET_PUBLISHED["pfc2d"])
    _print_summary(rows)
    ok = all(abs(r["error"]) <= 0.20 for r in rows if r["error"] is not None)
    print(f"  within +-20 % of P&C's PFC2D E, nu, UCS: {ok}")
    return table, rows


def run_envelope(rate):
    from dem.materials import calibrated_ledgerwood
    m = calibrated_ledgerwood()
    print(f"Ledgerwood (calibrated) strength envelope and Brazilian, rate {rate} 1/s",
          flush=True)
    from dem.genesis import Specimen
    # the calibration's own seed-0 specimen, reused rather than rebuilt
    spec = Specimen.from_npz(str(ROOT / "dem" / "data" / "ledgerwood_specimen_seed0.npz"))
    res = [ucs_test(spec, m, strain_rate_per_s=rate)]
    for p in (5e6, 10e6):
        res.append(biaxial_test(spec, m, p, strain_rate_per_s=rate))
    for r in res:
        print(f"  sigma3 {r.confining_stress_Pa / 1e6:5.1f} MPa: peak sigma1 "
              f"{r.peak_stress_Pa / 1e6:6.1f} MPa, E {r.youngs_modulus_Pa / 1e9:5.1f} GPa, "
              f"{r.n_bonds_broken} bonds broken, {r.info['wall_time_s']:.0f} s", flush=True)
    env = strength_envelope(res)
    print(f"  Mohr-Coulomb: cohesion {env['cohesion_Pa'] / 1e6:.1f} MPa, friction angle "
          f"{env['friction_angle_deg']:.1f} deg, intercept {env['ucs_intercept_Pa'] / 1e6:.1f}"
          f" MPa, R^2 {env['ols'].rsquared:.4f}")
    sq = _specimens(m, [0], 25e-3, 25e-3)[0]
    br = brazilian_test(sq, m, strain_rate_per_s=rate)
    ucs = res[0].peak_stress_Pa
    print(f"  Brazilian: disk {br.info['diameter_m'] * 1e3:.1f} mm, {br.info['n_particles']} "
          f"disks, sigma_t {br.peak_stress_Pa / 1e6:.2f} MPa, UCS/sigma_t "
          f"{ucs / br.peak_stress_Pa:.1f}, {br.info['wall_time_s']:.0f} s")
    return env, br


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("part", choices=["ledgerwood", "ldb", "envelope"])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--rate", type=float, default=1.0, help="axial strain rate [1/s]")
    ap.add_argument("--size", choices=["reduced", "full"], default="reduced")
    ap.add_argument("--write", action="store_true")
    a = ap.parse_args(argv)
    seeds = list(range(a.seeds))
    t = time.perf_counter()
    if a.part == "ledgerwood":
        run_ledgerwood(seeds, a.rate, a.write)
    elif a.part == "ldb":
        run_ldb(seeds, a.rate, a.size)
    else:
        run_envelope(a.rate)
    print(f"total {time.perf_counter() - t:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
