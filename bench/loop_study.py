"""Detection study of the validation loop on virtual-lab drill-off campaigns.

For each injected effect (moderate strength: the virtual lab's documented
strengths), for effect-free campaigns and for pairs of effects, run the loop
on ``--n`` thesis-size campaigns (15 runs each, 2 % UCS scatter between runs)
and print how often the injected effect is named (exactly; and counting an
"A or B" answer that holds it), how often a not-injected effect is named, and
the held-out RMSE ratio after/before:

- ``RMSE halved`` is the loop's own held-out error (the structure chosen on all
  runs, its parameters refitted per fold: slightly optimistic);
- ``nested`` (``--nested K``, default 5) re-runs the whole loop -- effect
  selection included -- inside each of K outer folds of runs and predicts the
  outer fold with what was chosen without it: the honest held-out figure.

Seeds: campaign seeds are ``--seed0 .. --seed0 + n - 1`` (default 60000-60049,
a range never used while the loop was developed; development used seeds
below 1000, 20000-21999 and 50000-50049, the tests 30000-30999, the calibration campaigns
910001-910003).

    python bench/loop_study.py --n 50 [--nested 5] [--csv rows.csv]

Run from the repository root with ``PYTHONPATH=.`` (``reports`` is not an
installed package); single-threaded; ``nice -n 10`` on a shared machine.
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
    ap.add_argument("--seed0", type=int, default=60_000, help="first campaign seed")
    ap.add_argument("--nested", type=int, default=5,
                    help="outer folds of the nested held-out error (0: off)")
    ap.add_argument("--gain-test", action="store_true",
                    help="also require the bootstrap lower bound of the held-out gain > 0")
    ap.add_argument("--csv", help="write the per-campaign rows here")
    ap.add_argument("--only", nargs="*", help="conditions to run (effect names, 'none', "
                                               "pairs as a+b)")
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
        part = detection_study(seeds, [cond], cal, nested_folds=args.nested,
                               diagnostics=False, n_boot=200,
                               gain_test=args.gain_test)
        rows.append(part)
        s = summarise_study(part).iloc[0]
        line = (f"{s['effects']:>28s}: n={s['n']} exact {s['named_rate']:.2f} "
                f"[{s['named_ci_low']:.2f}, {s['named_ci_high']:.2f}] (or-alternative "
                f"{s['named_or_alt_rate']:.2f}, ambiguous {s['ambiguous_rate']:.2f}) injected "
                f"found {s['hit_rate']:.2f}  not-injected named {s['false_positive_rate']:.2f} "
                f"[{s['fp_ci_low']:.2f}, {s['fp_ci_high']:.2f}]  RMSE halved "
                f"{s['halved_rate']:.2f} (median ratio {s['median_rmse_ratio']:.3f})")
        if args.nested:
            line += (f"  nested: halved {s['nested_halved_rate']:.2f} (median ratio "
                     f"{s['median_nested_ratio']:.3f}), folds choosing the injected set "
                     f"{s['nested_fold_correct']:.2f}")
        print(line + f"  ({s['mean_elapsed_s']:.2f} s/loop)", flush=True)
        found = part["named"].value_counts().to_dict()
        print(f"{'':>30s}named: {found}", flush=True)
    allrows = pd.concat(rows, ignore_index=True)
    if args.csv:
        allrows.to_csv(args.csv, index=False)
    print(f"total {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
