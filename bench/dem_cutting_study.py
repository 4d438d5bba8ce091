"""Verification studies of the cutting environment (prints tables; not a test).

    python bench/dem_cutting_study.py scratch [--depths-mm 0.5 1 1.5 2] [--length-mm 15]
                                              [--clean-level 0..3] [--zone-mm 2.5]
    python bench/dem_cutting_study.py tool [--wob-kn 30] [--mass-kg 2] [--lattice-nx 120]

``scratch``: fixed-depth cuts with a sharp cutter (``second="up"``) on the shipped
calibrated Ledgerwood specimen (top layer of the 25 mm x 50 mm seed-0 specimen),
Fs against depth: slope, R^2 of a line through the shallow depths, intrinsic
specific energy eps = Fs / (w d) against the material's UCS (Richard et al.
2012, "The scratch test as a means to measure strength of sedimentary rocks",
Rock Mech Rock Eng 45:3, doi:10.1007/s00603-012-0251-1: in the ductile regime
eps ~ UCS), Fn/Fs.

``tool``: force-controlled cuts (rigid and pVARD) and the mean vertical rock
force against W over the engaged part of the cut.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

import dem
from dem.calibration import build_state
from dem.cutting import Cleaning, Cutter, CuttingRun, PvardTool, RigidTool, summarize
from dem.genesis import Specimen
from dem.materials import calibrated_ledgerwood


def specimen_state(layer_m):
    from importlib import resources
    mat = calibrated_ledgerwood()
    with resources.files("dem").joinpath("data/ledgerwood_specimen_seed0.npz").open("rb") as f:
        sp = Specimen.from_npz(f)
    st = build_state(sp, mat)
    return st.subset(st.y_m > sp.height_m - layer_m), mat


def _cleaning(level, zone_mm):
    return None if level == 0 else Cleaning(level, zone_m=zone_mm * 1e-3)


def scratch(depths_mm, length_mm, layer_mm, speed, level, zone_mm, pressure_mpa=0.0,
            safety=0.8):
    rows = []
    for d in depths_mm:
        st, mat = specimen_state(layer_mm * 1e-3)
        t0 = time.time()
        run = CuttingRun(st, mat.contact, dem.DampingParams(mat.local_damping),
                         Cutter(length_m=4e-3, second="up"), speed_m_s=speed, depth_m=d * 1e-3,
                         cleaning=_cleaning(level, zone_mm), pressure_Pa=pressure_mpa * 1e6,
                         safety=safety)
        res = run.run(length_mm * 1e-3)
        row = summarize(res, porosity=mat.porosity)
        row["wall_s"] = time.time() - t0
        rows.append(row)
        print(f"V={speed:g} m/s dt={run.sim.dt_s:.3g} s p={pressure_mpa:.1f} MPa d={d:.2f} mm  Fs={row['fs_mean_N'] / 1e3:8.2f} kN/m  Fn/Fs={row['fn_over_fs']:.2f}  "
              f"eps={row['specific_energy_Pa'] / 1e6:6.1f} MPa  MSE={row['mse_thesis_Pa'] / 1e6:6.1f}"
              f" MPa  cracks={row['crack_events']}  wall={row['wall_s']:.0f} s", flush=True)
    d = np.array(depths_mm) * 1e-3
    fs = np.array([r["fs_mean_N"] for r in rows])
    if d.size < 3:
        return
    A = np.c_[d, np.ones_like(d)]
    coef, res_, *_ = np.linalg.lstsq(A, fs, rcond=None)
    r2 = 1 - np.sum((fs - A @ coef) ** 2) / np.sum((fs - fs.mean()) ** 2)
    ucs = np.mean([s["ucs_MPa"] for s in calibrated_ledgerwood().achieved["per_seed"]])
    print(f"line Fs = {coef[0] / 1e6:.1f} MPa * d + {coef[1]:.0f} N/m, R^2 = {r2:.3f}; "
          f"slope/(w UCS) = {coef[0] / 1e6 / ucs:.2f}; eps/UCS = "
          + ", ".join(f"{r['specific_energy_Pa'] / 1e6 / ucs:.2f}" for r in rows)
          + f" (UCS {ucs:.1f} MPa)")


def lattice_state(nx, ny=8, r=0.5e-3):
    """A long bonded hex-lattice block with the calibrated material's laws."""
    mat = calibrated_ledgerwood()
    st = dem.State.hex_lattice(nx, ny, r, origin_m=(r, r), density_kg_m3=mat.density_kg_m3)
    dem.bond_touching(st, mat.bond)
    st.vx_m_s[:] = np.random.default_rng(0).normal(0.0, 1e-4, st.n)
    return st, mat


def tool(wob_kn, mass_kg, length_mm, layer_mm, speed, level, zone_mm, lattice_nx=0):
    for kind in ("rigid", "pvard"):
        st, mat = (lattice_state(lattice_nx) if lattice_nx else specimen_state(layer_mm * 1e-3))
        W = wob_kn * 1e3
        t = (RigidTool(W, mass_kg=mass_kg) if kind == "rigid"
             else PvardTool(W, 2e6 * 1e2, 2e3, mass_kg=mass_kg))
        t0 = time.time()
        run = CuttingRun(st, mat.contact, dem.DampingParams(mat.local_damping), Cutter(),
                         speed_m_s=speed, tool=t, cleaning=_cleaning(level, zone_mm))
        res = run.run(length_mm * 1e-3)
        e = res.series[res.series["engaged"]]
        e = e.iloc[len(e) // 3:]
        T = e["time_s"].iloc[-1] - e["time_s"].iloc[0]
        J = e["rock_impulse_N_s"].iloc[-1] - e["rock_impulse_N_s"].iloc[0]
        row = summarize(res, porosity=mat.porosity)
        print(f"{kind}: W={W:.0f} N/m  mean F_rock/W = {J / T / W:.3f} over {T * 1e3:.2f} ms  "
              f"DOC mean={row['doc_mean_m'] * 1e3:.2f} mm  MSE={row['mse_thesis_Pa'] / 1e6:.0f} MPa  "
              f"vib amp={row['vibration_amplitude_m'] * 1e6:.0f} um f={row['vibration_frequency_hz']:.0f}"
              f" Hz  wall={time.time() - t0:.0f} s", flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("study", choices=["scratch", "tool"])
    ap.add_argument("--depths-mm", type=float, nargs="+", default=[0.5, 1.0, 1.5, 2.0])
    ap.add_argument("--length-mm", type=float, default=15.0)
    ap.add_argument("--layer-mm", type=float, default=10.0)
    ap.add_argument("--speed-m-s", type=float, nargs="+", default=[4.0])
    ap.add_argument("--safety", type=float, nargs="+", default=[0.8],
                    help="fractions of the critical time step (convergence in dt)")
    ap.add_argument("--wob-kn", type=float, default=30.0)
    ap.add_argument("--mass-kg", type=float, default=2.0)
    ap.add_argument("--clean-level", type=int, default=1, help="0: no cleaning")
    ap.add_argument("--zone-mm", type=float, default=2.5)
    ap.add_argument("--pressure-mpa", type=float, nargs="+", default=[0.0])
    ap.add_argument("--lattice-nx", type=int, default=0,
                    help="tool study on a long bonded hex lattice of this many columns")
    a = ap.parse_args()
    if a.study == "scratch":
        for p in a.pressure_mpa:
            for v in a.speed_m_s:
                for sf in a.safety:
                    scratch(a.depths_mm, a.length_mm, a.layer_mm, v, a.clean_level,
                            a.zone_mm, p, sf)
    else:
        tool(a.wob_kn, a.mass_kg, a.length_mm, a.layer_mm, a.speed_m_s[0], a.clean_level,
             a.zone_mm, a.lattice_nx)


if __name__ == "__main__":
    main()
