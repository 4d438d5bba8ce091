"""``bitrock acoustic``: per-run AE figures (hits, events, rate, energy, b-value).

`analyse_paths` is the function behind the command, usable from Python; the
handler only parses arguments and prints. Files are read with `labdata.io.load`
and folders with `labdata.campaign.load_campaign` (AE records only).
"""
from __future__ import annotations

import argparse
import math

import numpy as np
from pathlib import Path

from labdata import jsonio
from labdata.errors import InputError

from .analysis import AEConfig, analyse_run

__all__ = ["register", "analyse_paths", "ACOUSTIC_VERSION"]

ACOUSTIC_VERSION = 1

EPILOG = """\
Per run: hits, events (coincident hits on >= --min-channels sensors; electrical
transients -- every channel within less than the smallest physical arrival
spread, or a flat spectrum -- are marked noise and left out of what follows), event
rate in the drilling window [1/s] (censored when a channel reached the DAQ's
record cap: then a lower bound), mean and median event energy [V^2 s at the
sensor, gain removed, noise floor subtracted], b-value (Aki-Utsu, M = dB_AE/20)
with its standard error, and the QC flags.

Exit status: 0; 2 on a user error (unreadable file, no AE record, bad option).

JSON output (--json; keys sorted, NaN as null):
  acoustic_version  1
  runs              list, one object per AE record:
    run, source            run id and file
    summary                records, records_per_channel, hits, events,
                           drilling_window_s, event_rate_per_s, event_rate_censored,
                           event_rate_live_per_s, capped, capped_channels,
                           mean_energy_V2s, median_energy_V2s, energy_events,
                           b_value, b_value_error, b_value_n, b_value_mc_dB,
                           gain_db (null when unknown), gain_applied_db,
                           time_source, time_origin_ns, time_origin_utc
                           (the absolute time the run-relative times count
                           from), time_origin, variable_length,
                           record_samples_min, record_samples_max,
                           hits_signal, noise_hits, noise_events,
                           noise_hits_simultaneous, noise_hits_broadband,
                           noise_spread_s, noise_spread_basis,
                           located_events (events located from their picks when
                           the side-car has sensor_locations_mm and a wave speed
                           is known), qc_codes
    qc                     list of {code, severity, message, channel, value}
    config                 the analysis settings
    hits                   (--hits only) one object per hit: channel, record,
                           arrival_ns, arrival_s (run-relative),
                           arrival_abs_ns, arrival_utc (absolute, ISO 8601
                           with ns), amplitude_V, amplitude_dB,
                           duration_s, rise_time_s, counts, energy_V2s, marse_Vs,
                           signal_strength_Vs, ra_s_per_V, average_frequency_Hz,
                           peak_frequency_Hz, spectral_flatness, event,
                           noise, noise_reason, retrigger, clipped, truncated ...
    event_location         (--locate-event) x_m, y_m, z_m, their *_uncertainty_m,
                           origin_s (from the record's first sample),
                           residual_rms_s, n_picks, outliers, first_sample_utc;
                           with --hits also event_picks (per channel: pick_s,
                           first_pass_s, predicted_s, snr, clear)
    acquisition_comparison  (Vallen .tradb with its .pridb) bitrock's hits against
                           the acquisition's: pairs, unmatched_acquisition,
                           unmatched_bitrock, median_abs_d_amplitude_dB,
                           median_energy_ratio, median/p95 of |d rise time|,
                           |d duration|, |d counts|; with --hits also
                           acquisition_pairs (one object per pair)
  failures          list of {path, message}: files of a folder that could not be read
"""


def _records(path):
    """AE records under ``path`` and the failures of a folder."""
    p = Path(path)
    if p.is_dir():
        from labdata.campaign import load_campaign
        camp = load_campaign(p)
        recs = camp.by_kind("ae") if hasattr(camp, "by_kind") else [
            r for r in camp.records if r.kind == "ae"]
        fails = [(str(a), str(b)) for a, b in camp.failures]
        if not recs:
            raise InputError(f"{p}: no AE record in this folder")
        return recs, fails
    if not p.exists():
        raise FileNotFoundError(2, "No such file or directory", str(p))
    from labdata.io import load
    rec = load(p)
    if getattr(rec, "kind", None) != "ae":
        raise InputError(f"{p}: not an AE record (detected kind {rec.kind!r})")
    return [rec], []


def locate_record(rec, wave_speed_m_s=None, plane_z_m=None) -> dict:
    """Pick and locate a record that holds one event (`acoustic.location.pick_and_locate`).

    Parameters
    ----------
    rec : AEHits
        One event, one trace per sensor; side-car ``sensor_locations_mm`` and
        ``pretrigger_s`` (or ``pretrigger_samples``).
    wave_speed_m_s : float, optional
        P speed (default the side-car's ``wave_speed_m_s``). [m/s]
    plane_z_m : float, optional
        Locate on the plane ``z = plane_z_m`` (a fault; x, y free) instead of in 3D. [m]

    Returns
    -------
    dict
        ``location`` (`acoustic.location.Location.to_dict`), ``picks`` (DataFrame),
        ``first_sample_utc``.

    Raises
    ------
    InputError
        No sensor coordinates, no wave speed or no pre-trigger in the metadata.
    """
    from .location import pick_and_locate
    from .noise import sensor_positions_m
    from .stack import utc_iso
    meta = rec.meta or {}
    pos = sensor_positions_m(meta, [tr.id for tr in rec.data])
    v = wave_speed_m_s or meta.get("wave_speed_m_s")
    if len(pos) < 5 or not v:
        raise InputError(f"{rec.source}: --locate-event needs sensor_locations_mm in the "
                         "side-car for at least 5 channels and a wave speed (--wave-speed)")
    fs = float(rec.data[0].stats.sampling_rate)
    pre = meta.get("pretrigger_samples")
    if pre is None and meta.get("pretrigger_s") is not None:
        pre = int(round(float(meta["pretrigger_s"]) * fs))
    if pre is None:
        raise InputError(f"{rec.source}: --locate-event needs pretrigger_s or "
                         "pretrigger_samples (the samples before the event) in the side-car")
    free, fixed, region = (True, True, True), None, None
    if plane_z_m is not None:
        p = np.array(list(pos.values()))
        free, fixed = (True, True, False), (0.0, 0.0, float(plane_z_m))
        region = [[p[:, 0].min(), p[:, 0].max()], [p[:, 1].min(), p[:, 1].max()],
                  [plane_z_m, plane_z_m]]
    r = pick_and_locate(rec.data, pos, float(v), origin_sample=int(pre), free=free,
                        fixed=fixed, region_m=region)
    return {"location": r.location.to_dict(), "picks": r.picks,
            "first_sample_utc": utc_iso(int(rec.data[0].stats.starttime.ns))}


def analyse_paths(paths, config: AEConfig | None = None, hits=False, gain_db=None,
                  locate_event=False, plane_z_m=None) -> dict:
    """Analyse every AE record in ``paths`` (files or folders).

    Parameters
    ----------
    paths : list of str
        Files or campaign folders.
    config : AEConfig, optional
        Analysis settings.
    hits : bool
        Include the per-hit tables.
    gain_db : float, optional
        Preamp gain for every run, overriding the side-cars; without it (and without a
        side-car gain) a run is analysed at the recorded volts with a QC warning. [dB]

    Returns
    -------
    dict
        As the command's JSON output (see `EPILOG`), plus ``results`` (the
        `acoustic.analysis.AERunResult` objects).
    """
    runs, fails, results = [], [], []
    for path in paths:
        recs, f = _records(path)
        fails += f
        for rec in recs:
            res = analyse_run(rec, config=config, gain_db=gain_db)
            results.append(res)
            d = res.to_dict(hits=hits)
            d["source"] = rec.source
            if locate_event:
                loc = locate_record(rec, config.wave_speed_m_s if config else None,
                                    plane_z_m)
                d["event_location"] = loc["location"]
                d["event_location"]["first_sample_utc"] = loc["first_sample_utc"]
                if hits:
                    d["event_picks"] = loc["picks"]
            pri = (rec.meta or {}).get("vallen_pridb")
            if pri:
                from labdata.io.vallen import read_vallen_hits

                from .compare import compare_hits
                pairs, summ = compare_hits(res.hits, read_vallen_hits(pri),
                                           float(rec.data[0].stats.sampling_rate))
                d["acquisition_comparison"] = summ
                if hits:
                    d["acquisition_pairs"] = pairs
            runs.append(d)
    return {"acoustic_version": ACOUSTIC_VERSION, "runs": runs,
            "failures": [{"path": a, "message": b} for a, b in fails], "results": results}


def _fmt(v, spec):
    return "-" if v is None else format(v, spec)


def _handler(args) -> int:
    cfg = AEConfig(band_hz=(args.band[0], args.band[1]), threshold_sigma=args.threshold_sigma,
                   min_channels=args.min_channels,
                   coincidence_window_s=args.coincidence_window_us * 1e-6,
                   noise_rejection=not args.keep_noise, wave_speed_m_s=args.wave_speed)
    if args.gain_db is not None and not math.isfinite(args.gain_db):
        raise InputError(f"--gain-db: expected a finite gain in dB, got {args.gain_db!r}")
    out = analyse_paths(args.paths, cfg, hits=args.hits, gain_db=args.gain_db,
                        locate_event=args.locate_event,
                        plane_z_m=None if args.plane_z_mm is None else args.plane_z_mm * 1e-3)
    out.pop("results")
    if args.json:
        print(jsonio.dumps(out))
        return 0
    head = (f"{'run':<12} {'hits':>6} {'events':>6} {'rate_1/s':>9} {'mean_E_V2s':>11} "
            f"{'median_E_V2s':>12} {'b':>5} {'b_err':>5}  flags")
    print(head)
    for r in out["runs"]:
        s = r["summary"]
        flags = ",".join(s["qc_codes"]) + (" (rate censored)" if s["event_rate_censored"] else "")
        if s["noise_hits"]:
            flags += (f" [noise: {s['noise_hits']} hits, {s['noise_events']} events left "
                      "out]")
        print(f"{r['run']:<12} {s['hits']:>6} {s['events']:>6} {s['event_rate_per_s']:>9.3f} "
              f"{_fmt(s['mean_energy_V2s'], '11.3e')} {_fmt(s['median_energy_V2s'], '12.3e')} "
              f"{_fmt(s['b_value'], '5.2f')} {_fmt(s['b_value_error'], '5.2f')}  {flags}")
        if args.hits:
            cols = ["channel", "record", "arrival_s", "amplitude_dB", "energy_V2s",
                    "duration_s", "counts", "event"]
            for h in r["hits"].to_dict(orient="records"):
                print("   " + "  ".join(f"{c}={h[c]:.9g}" if isinstance(h[c], float)
                                        else f"{c}={h[c]}" for c in cols))
        loc = r.get("event_location")
        if loc:
            print(f"   event located at x = {loc['x_m']:.4f} +- {loc['x_uncertainty_m']:.4f} m, "
                  f"y = {loc['y_m']:.4f} m, z = {loc['z_m']:.4f} m from {loc['n_picks']} "
                  f"picks (rms {loc['residual_rms_s'] * 1e6:.2f} us)")
        c = r.get("acquisition_comparison")
        if c:
            print(f"   vs the acquisition's hits ({c['pairs']} pairs, "
                  f"{c['unmatched_acquisition']} of theirs and {c['unmatched_bitrock']} of "
                  f"ours unpaired): median |d amplitude| "
                  f"{_fmt(c['median_abs_d_amplitude_dB'], '.2f')} dB, median energy ratio "
                  f"{_fmt(c['median_energy_ratio'], '.3f')}, median "
                  f"|d rise time| {_fmt(c['median_abs_d_rise_time_s'], '.2e')} s, median |d "
                  f"counts| {_fmt(c['median_abs_d_counts'], '.0f')}")
    for f in out["failures"]:
        print(f"failed: {f['path']}: {f['message']}")
    return 0


def register(subparsers) -> None:
    """Add ``bitrock acoustic`` to the ``bitrock`` command line."""
    p = subparsers.add_parser(
        "acoustic", help="AE hits, events, event rate, energies and b-value per run",
        description=__doc__.splitlines()[0], epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("paths", nargs="+", metavar="FILE_OR_FOLDER",
                   help="AE MiniSEED file(s) (with side-car), Vallen .tradb/.pridb, or "
                        "campaign folder(s)")
    p.add_argument("--json", action="store_true", help="JSON output (fields below)")
    p.add_argument("--hits", action="store_true", help="include the per-hit table")
    p.add_argument("--band", nargs=2, type=float, default=(50e3, 300e3),
                   metavar=("LOW_HZ", "HIGH_HZ"), help="detection band [Hz] (50e3 300e3)")
    p.add_argument("--threshold-sigma", type=float, default=6.0,
                   help="threshold in multiples of the channel noise RMS (6)")
    p.add_argument("--min-channels", type=int, default=2,
                   help="sensors an event needs (2)")
    p.add_argument("--coincidence-window-us", type=float, default=60.0,
                   help="coincidence window after the first arrival [us] (60)")
    p.add_argument("--keep-noise", action="store_true",
                   help="do not reject electrical transients (all channels at once, flat "
                        "spectrum) from the rates, energies and b-value")
    p.add_argument("--wave-speed", type=float, default=None, metavar="M_PER_S",
                   help="wave speed [m/s] for the noise test's smallest physical arrival "
                        "spread (default: the side-car's wave_speed_m_s)")
    p.add_argument("--locate-event", action="store_true",
                   help="each file holds one event (a window cut around it, with "
                        "sensor_locations_mm and pretrigger_s in the side-car): pick its P "
                        "arrivals (causal high-pass, AIC) and locate it")
    p.add_argument("--plane-z-mm", type=float, default=None, metavar="Z_MM",
                   help="with --locate-event: locate on the plane z = Z_MM (a fault), x and "
                        "y free")
    p.add_argument("--gain-db", type=float, default=None, metavar="DB",
                   help="preamp gain [dB] for every run, overriding the side-car; without "
                        "one the run is analysed at the recorded volts (QC warning)")
    p.set_defaults(func=_handler)
