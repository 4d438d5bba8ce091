"""A synthetic DEM sweep table with the columns of the shipped cached sweep.

Every quantity is a known function of the bit WOB (and the seed, for the scatter), so the
report's interpolation, DOC -> ROP mapping, errors and rank correlations can be checked
by hand.
"""
import pandas as pd

TOOLS = {"rigid": ("rigid", 0.0, 0.0), "medium": ("pvard", 2.0e6, 2.0e3),
         "strong": ("pvard", 1.0e6, 2.0e3)}
BIT_WOB_KN = (2.0, 3.0, 4.0, 5.0, 6.0)
SEEDS = (0, 1)


def doc_m(compliance, bit_wob_kN, seed):
    """DOC per cutter: linear in WOB, +-2 um between the two seeds. [m]"""
    slope = {"rigid": 2.0e-5, "medium": 2.5e-5, "strong": 3.0e-5}[compliance]
    return slope * bit_wob_kN + (2e-6 if seed else -2e-6)


def sweep_rows(rpm=300.0):
    rows = []
    for comp, (tool, k, c) in TOOLS.items():
        for w in BIT_WOB_KN:
            for seed in SEEDS:
                d = doc_m(comp, w, seed)
                rows.append({"tool": tool, "compliance": comp, "wob_N": w * 500.0,
                             "bit_wob_kN": w, "pressure_Pa": 0.0, "seed": seed,
                             "stiffness_N_m": k, "damping_N_s_m": c, "doc_mean_m": d,
                             "rop_m_per_h": 2 * d * rpm * 60.0,
                             "mse_thesis_Pa": 8e7 / w, "crack_events": int(100 * w),
                             "crack_events_per_m": 1000.0 * w + 10 * seed,
                             "crack_energy_J_per_m": 0.5 * w ** 2,
                             "fragments": 10 + int(w), "fragment_d50_m": 1e-3 * (1 + 0.1 * w)})
    return pd.DataFrame(rows)


def write_sweep(path, rpm=300.0):
    sweep_rows(rpm).to_csv(path, index=False)
    return path
