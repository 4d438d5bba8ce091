"""``bitrock dem ...`` sub-commands.

``bitrock dem bench`` times the engine on the peer benchmark (`dem.bench`) with 1
and 2 Numba threads and LAMMPS (one rank) on the same assembly in the same
invocation, and prints particle-steps per second and the ratios. The CLI is the
only place in ``dem`` that touches files: it reads the peer's ``bonded_*.xyr``
and ``bonded_*.bonds`` tables and starts the LAMMPS binary.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from .errors import DemError

TAGS = {5000: "5k", 20000: "20k"}


def register(subparsers) -> None:
    p = subparsers.add_parser("dem", help="2D bonded-particle DEM: engine benchmark, cutting "
                                          "runs and sweeps")
    sub = p.add_subparsers(dest="dem_command", metavar="DEM_COMMAND")
    b = sub.add_parser(
        "bench", help="particle-steps/s of the Numba engine vs LAMMPS on the cutting benchmark",
        description=_bench.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    _bench_arguments(b)
    b.set_defaults(func=_bench)
    from .cutting_cli import register_cutting
    register_cutting(sub)
    p.set_defaults(func=lambda args: (p.print_help(), 0)[1])


def _bench_arguments(b):
    b.add_argument("--n", type=int, default=5000, choices=sorted(TAGS),
                   help="particles: 5000 or 20000 (default 5000)")
    b.add_argument("--steps", type=int, default=None,
                   help="time steps (default the peer's: 20000 for 5k, 5000 for 20k)")
    b.add_argument("--threads", default="1,2", help="comma-separated Numba thread counts")
    b.add_argument("--lammps", action=argparse.BooleanOptionalAction, default=True,
                   help="also run LAMMPS (one rank) on the same assembly")
    b.add_argument("--work", default=os.environ.get(
        "BENCH_WORK", str(Path.home() / ".cache" / "bitrock-lammps-bench")),
        help="folder with bonded_{5k,20k}.{xyr,bonds,data} and bench.in "
             "(made by shared/bench/lammps/setup.sh)")
    b.add_argument("--lmp-venv", default=os.environ.get(
        "LMP_VENV", str(Path.home() / ".cache" / "bitrock-lammps")),
        help="virtual environment holding the lammps[mpi] wheel")
    b.add_argument("--case", default=None,
                   help="path prefix of other PREFIX.xyr / PREFIX.bonds tables (no LAMMPS)")
    b.add_argument("--profile", action="store_true",
                   help="split each run's time by phase of the step (cycle counter, x86-64)")
    b.add_argument("--roofline", action=argparse.BooleanOptionalAction, default=True,
                   help="measure the memory bandwidth (STREAM-like triad) in the same run "
                        "and state the fraction of it the engine moves (default on)")
    b.add_argument("--json", action="store_true", help="print one JSON object instead of a table")


def _read_tables(prefix: Path):
    xyr_p, bonds_p = Path(f"{prefix}.xyr"), Path(f"{prefix}.bonds")
    for p in (xyr_p, bonds_p):
        if not p.is_file():
            raise DemError(f"{p}: not found; build the peer assembly with "
                           f"'bash shared/bench/lammps/setup.sh' (or pass --case/--work)")
    try:
        xyr = np.loadtxt(xyr_p, ndmin=2)
        pairs = np.loadtxt(bonds_p, dtype=np.int64, ndmin=2)
    except ValueError as exc:
        raise DemError(f"{prefix}: cannot parse the x y r / bond tables: {exc}") from None
    if xyr.shape[1] != 3:
        raise DemError(f"{xyr_p}: need 3 columns x y r [m], found {xyr.shape[1]}")
    if pairs.size and pairs.shape[1] != 2:
        raise DemError(f"{bonds_p}: need 2 columns (0-based particle pairs), found {pairs.shape[1]}")
    return xyr, pairs.reshape(-1, 2)


def _run_lammps(work: Path, venv: Path, data: str, steps: int) -> dict:
    from .bench import parse_lammps_log
    cands = sorted(venv.glob("lib/python3*/site-packages/lammps/lmp"))
    if not cands:
        raise DemError(f"{venv}: no LAMMPS binary lib/python3*/site-packages/lammps/lmp; "
                       f"run shared/bench/lammps/setup.sh or pass --no-lammps")
    env = dict(os.environ, LD_LIBRARY_PATH=str(venv / "lib"))
    cmd = [str(cands[0]), "-in", "bench.in", "-var", "DATA", data, "-var", "NSTEPS",
           str(steps), "-var", "BOND", "rotational", "-log", "none"]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        tail = (proc.stdout + proc.stderr)[-400:]
        raise DemError(f"LAMMPS failed (exit {proc.returncode}) in {work}: {tail}")
    out = parse_lammps_log(proc.stdout)
    out["wall_s"] = wall
    out["particle_steps_per_s"] = out["atoms"] * out["steps"] / out["loop_time_s"]
    if out["bonds_initial"] is not None:
        out["bonds_broken"] = out["bonds_initial"] - out["bonds_final"]
    return out


def _bench(args) -> int:
    """Cutting benchmark: Numba engine (1 and 2 threads) vs LAMMPS, same assembly.

    Prints particle-steps per second (N x steps / seconds of the time-step loop)
    for each run (with LAMMPS: the mean of a run before and a run after the peer's,
    both printed, so a drift of a shared machine's speed cancels), the ratios
    Numba/LAMMPS, the speed-up of each thread count over one
    thread, and the roofline line: bytes the step moves per particle-step (each
    array it touches counted once a step, `dem.bench.step_bytes`) times the
    particle-steps per second, against the memory bandwidth of a STREAM-like triad
    measured in the same invocation on as many threads. The step's arrays (about
    0.7 MB per 1000 particles) fit in a large L3 cache, so the fraction can exceed 1:
    it says how far the engine is from being limited by memory bandwidth.
    ``--profile`` adds the split of each run's time by phase (`dem.bench.PROFILE_PHASES`).

    JSON fields (--json): ``n_particles, n_bonds, bonds_per_particle, steps, numba``
    (list: ``threads, seconds, particle_steps_per_s, bonds_broken, rebuilds,
    energy_residual_fraction, bytes_per_particle_step``, ``particle_steps_per_s_runs``
    (before and after LAMMPS) with LAMMPS, ``speedup`` over one thread,
    ``triad_bytes_per_s`` and ``roofline_fraction`` with --roofline, ``profile``
    with --profile), ``lammps`` (``loop_time_s, wall_s, particle_steps_per_s,
    bonds_broken`` or null), ``ratio_per_thread`` (Numba 1 thread / LAMMPS 1 rank)
    and ``ratio_best`` (fastest Numba run / LAMMPS 1 rank).
    """
    from .bench import PEER_STEPS, PROFILE_PHASES, peer_case, time_engine, triad_bandwidth
    try:
        threads = [int(t) for t in str(args.threads).split(",") if t.strip()]
    except ValueError:
        raise DemError(f"--threads {args.threads!r}: need comma-separated integers") from None
    if not threads or min(threads) < 1:
        raise DemError(f"--threads {args.threads!r}: need thread counts >= 1")
    work = Path(args.work)
    if args.case:
        prefix, use_lammps = Path(args.case), False
    else:
        prefix, use_lammps = work / f"bonded_{TAGS[args.n]}", args.lammps
    xyr, pairs = _read_tables(prefix)
    steps = args.steps if args.steps is not None else PEER_STEPS.get(len(xyr), 1000)
    if steps < 1:
        raise DemError(f"--steps {steps}: must be >= 1")

    def make():
        return peer_case(xyr[:, 0], xyr[:, 1], xyr[:, 2], pairs)

    runs = [time_engine(make, steps, th, profile=args.profile) for th in threads]
    lmp = None
    if use_lammps:
        lmp = _run_lammps(work, Path(args.lmp_venv), prefix.name + ".data", steps)
        # A-B-A: the engine again after LAMMPS, so a drift of the machine's speed over
        # the peer's minute of running (other tenants of a shared host) shows and
        # cancels to first order: each thread count's figure is the mean of its two runs
        for r in runs:
            if "profile" in r:
                r["profile"]["run_seconds"] = r["seconds"]
            again = time_engine(make, steps, r["threads"])
            r["particle_steps_per_s_runs"] = [r["particle_steps_per_s"],
                                              again["particle_steps_per_s"]]
            r["particle_steps_per_s"] = 0.5 * sum(r["particle_steps_per_s_runs"])
            r["seconds"] = r["n_particles"] * steps / r["particle_steps_per_s"]
    one = [r for r in runs if r["threads"] == 1]
    for r in runs:
        r["speedup"] = r["particle_steps_per_s"] / one[0]["particle_steps_per_s"] if one else None
        if args.roofline:
            r["triad_bytes_per_s"] = triad_bandwidth(r["threads"])
            r["roofline_fraction"] = (r["bytes_per_particle_step"] * r["particle_steps_per_s"]
                                      / r["triad_bytes_per_s"])
    res = {"n_particles": runs[0]["n_particles"], "n_bonds": runs[0]["n_bonds"],
           "bonds_per_particle": runs[0]["bonds_per_particle"], "steps": steps,
           "numba": runs, "lammps": lmp, "ratio_per_thread": None, "ratio_best": None}
    if lmp:
        one = [r for r in runs if r["threads"] == 1]
        if one:
            res["ratio_per_thread"] = one[0]["particle_steps_per_s"] / lmp["particle_steps_per_s"]
        res["ratio_best"] = max(r["particle_steps_per_s"] for r in runs) / lmp["particle_steps_per_s"]
    if args.json:
        print(json.dumps(_json_safe(res), sort_keys=True))
        return 0
    print(f"cutting benchmark: N={res['n_particles']}, bonds={res['n_bonds']} "
          f"({res['bonds_per_particle']:.2f} per particle), steps={steps}, dt=2e-8 s, "
          f"cutter 5 m/s, depth of cut 3 mm")
    print(f"{'engine':22s} {'seconds':>9s} {'p-steps/s':>11s} {'bonds broken':>13s} "
          f"{'speed-up':>9s}")
    for r in runs:
        sp = f"{r['speedup']:9.2f}" if r["speedup"] is not None else f"{'-':>9s}"
        both = r.get("particle_steps_per_s_runs")
        aba = (f"   (mean of {both[0]:.3e} before and {both[1]:.3e} after LAMMPS)"
               if both else "")
        print(f"{'numba ' + str(r['threads']) + ' thread(s)':22s} {r['seconds']:9.2f} "
              f"{r['particle_steps_per_s']:11.3e} {r['bonds_broken']:13d} {sp}{aba}")
    if lmp:
        print(f"{'lammps 1 rank':22s} {lmp['loop_time_s']:9.2f} "
              f"{lmp['particle_steps_per_s']:11.3e} {lmp.get('bonds_broken', -1):13d}")
        if res["ratio_per_thread"] is not None:
            print(f"ratio numba(1 thread)/lammps(1 rank) = {res['ratio_per_thread']:.2f}")
        print(f"ratio best numba/lammps(1 rank)      = {res['ratio_best']:.2f}")
    for r in runs:
        if args.roofline:
            moved = r["bytes_per_particle_step"] * r["particle_steps_per_s"]
            print(f"roofline {r['threads']} thread(s): {r['bytes_per_particle_step']:.0f} B per "
                  f"particle-step x {r['particle_steps_per_s']:.3e}/s = {moved / 1e9:.1f} GB/s; "
                  f"triad {r['triad_bytes_per_s'] / 1e9:.1f} GB/s on {r['threads']} thread(s): "
                  f"{r['roofline_fraction']:.2f} of the memory bandwidth")
        if args.profile:
            p = r["profile"]
            sec = p.get("run_seconds", r["seconds"])
            split = ", ".join(f"{k} {100 * p[k] / sec:.1f} %" for k in PROFILE_PHASES)
            print(f"profile {r['threads']} thread(s) (first run, {sec:.2f} s): {split}")
    return 0


def _json_safe(obj):
    # dem imports no sibling package, so it follows labdata.jsonio's rules by hand:
    # sorted keys, NaN/inf -> null, numpy scalars -> Python numbers
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    return obj


def bench_main(argv=None) -> int:
    """Entry point of ``bench/dem_bench.py`` (same options as ``bitrock dem bench``)."""
    p = argparse.ArgumentParser(prog="dem_bench", description=_bench.__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    _bench_arguments(p)
    args = p.parse_args(argv)
    try:
        return _bench(args)
    except DemError as exc:
        print(f"dem_bench: error: {exc}", file=sys.stderr)
        return 2
