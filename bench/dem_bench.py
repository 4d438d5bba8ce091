#!/usr/bin/env python3
"""Cutting benchmark of the dem engine against LAMMPS (same as ``bitrock dem bench``).

Run ``bash shared/bench/lammps/setup.sh`` once (installs lammps[mpi] into
~/.cache/bitrock-lammps and builds the bonded assemblies), then::

    python bench/dem_bench.py --n 5000 --threads 1,2
    python bench/dem_bench.py --n 20000 --threads 1,2
    python bench/dem_bench.py --n 5000 --steps 2000 --no-lammps   # quick look

The figure is the ratio Numba/LAMMPS measured back to back in one invocation.
"""
import sys

from dem.cli import bench_main

if __name__ == "__main__":
    sys.exit(bench_main(sys.argv[1:]))
