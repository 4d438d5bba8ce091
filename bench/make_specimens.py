"""Rebuild the shipped cutting specimens by genesis from their registered settings and seed.

    python bench/make_specimens.py [--check] [NAME ...]

Without names: every entry of `dem.cutting.specimens.SPECIMENS` except the
calibration's own ``ledgerwood_seed0`` (rebuilt by ``bench/dem_calibrate.py``).
``--check`` rebuilds and compares the digest with the shipped file instead of
writing it. Genesis is deterministic for a seed, so a rebuild is bit-identical.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from dem.cutting.specimens import SPECIMENS, load_specimen, regenerate_specimen  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "dem" / "data"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*")
    ap.add_argument("--check", action="store_true")
    a = ap.parse_args()
    names = a.names or [n for n in SPECIMENS if n != "ledgerwood_seed0"]
    bad = 0
    for name in names:
        t0 = time.perf_counter()
        sp = regenerate_specimen(name)
        r = sp.radii_m
        line = (f"{name}: {sp.n_particles} disks, {sp.n_bonds} bonds, radii "
                f"{r.min() * 1e3:.3f}-{r.max() * 1e3:.3f} mm, porosity {sp.porosity:.3f}, "
                f"sha256 {sp.sha256[:12]}, {time.perf_counter() - t0:.1f} s")
        if a.check:
            same = load_specimen(name).sha256 == sp.sha256
            bad += not same
            print(line, "matches the shipped file" if same else "DIFFERS from the shipped file")
        else:
            path = DATA / SPECIMENS[name]["file"]
            sp.to_npz(path)
            print(line, f"-> {path} ({path.stat().st_size / 1e3:.0f} kB)")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
