"""Detection study of the validation loop on virtual-lab drill-off campaigns.

For each injected effect (moderate strength: the virtual lab's documented
strengths), for effect-free campaigns and for pairs of effects, run the loop
on ``--n`` thesis-size campaigns (15 runs each, 2 % UCS scatter between runs)
and print how often the injected effect is named, how often an effect-free
campaign gives a false detection, and the held-out RMSE ratio after/before.

Seeds: campaign seeds are ``--seed0 .. --seed0 + n - 1`` (default 20000-20049,
a range never used while the loop was developed; development used seeds
below 1000, the calibration campaigns use 910001-910003).

    python bench/loop_study.py --n 50 [--csv rows.csv]
"""
from __future__ import annotations

import argparse
import time

import pandas as pd

from reports.validation.rom import BitRockROM
from reports.validation.study import (STUDY_EFFECTS, calibration_table, detection_study,
                                      summarise_study)

PAIRS = (("spring_closure", "bhp_holddown"), ("bit_bounce", "bit_wear"),
         ("rpm_sag", "bit_wear"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=50, help="campaigns per condition")
    ap.add_argument("--seed0", type=int, default=20_000, help="first campaign seed")
    ap.add_argument("--csv", help="write the per-campaign rows here")
    ap.add_argument("--only", nargs="*", help="conditions to run (effect names, 'none')")
    args = ap.parse_args(argv)
    conditions = [(e,) for e in STUDY_EFFECTS] + [()] + [tuple(p) for p in PAIRS]
    if args.only:
        conditions = [c for c in conditions if ("+".join(c) or "none") in args.only]
    t0 = time.perf_counter()
    cal = calibration_table()
    rom = BitRockROM().calibrate(cal)
    fit = rom.fit(cal)
    reps = 200
    t1 = time.perf_counter()
    for _ in range(reps):
        fit.predict(cal)
    dt = (time.perf_counter() - t1) / reps
    print(f"ROM prediction of {len(cal)} steps: {1e3 * dt:.3f} ms "
          f"({len(cal) / dt:.0f} steps/s, table conversion included)", flush=True)
    seeds = range(args.seed0, args.seed0 + args.n)
    rows = []
    for cond in conditions:
        part = detection_study(seeds, [cond], cal, diagnostics=False, n_boot=200)
        rows.append(part)
        s = summarise_study(part).iloc[0]
        print(f"{s['effects']:>30s}: n={s['n']} exact set {s['named_rate']:.2f} "
              f"[{s['named_ci_low']:.2f}, {s['named_ci_high']:.2f}]  injected found "
              f"{s['hit_rate']:.2f}  not-injected effect found "
              f"{s['false_positive_rate']:.2f} [{s['fp_ci_low']:.2f}, {s['fp_ci_high']:.2f}]  "
              f"RMSE halved {s['halved_rate']:.2f}  median ratio {s['median_rmse_ratio']:.3f}  "
              f"({s['mean_elapsed_s']:.2f} s/loop)", flush=True)
        found = part["found"].value_counts().to_dict()
        print(f"{'':>32s}found: {found}", flush=True)
    allrows = pd.concat(rows, ignore_index=True)
    if args.csv:
        allrows.to_csv(args.csv, index=False)
    print(f"total {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
