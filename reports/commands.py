"""``bitrock report CAMPAIGN OUT [--config FILE]`` and ``bitrock demo OUT``: campaign reports."""
from __future__ import annotations

import argparse
import sys

__all__ = ["register", "real_samples_dir"]

EPILOG = """\
Writes OUT/report.html (self-contained: open it in any browser, offline),
OUT/tables/*.csv (every table, all rows, floats in one fixed format),
OUT/figures/*.png and *.svg, and OUT/provenance.json (package versions,
configuration, seeds, SHA-256 of every input file, command line, time, the
status of each section and the SHA-256 of each table).

Sections: inventory and QC (with the files that failed and why), damper,
drill-off, cuttings, acoustic emission, DEM, validation loop, provenance. A
section whose data or analysis is missing says "not available" and why; the
gaps are listed at the top of the report and printed here.

Folders of real files: the bitrock-format.toml in a data folder (or a folder above)
says what headerless or foreign-named files hold; --format FILE gives one profile for
the whole folder (a mixed corpus: examples/real/profiles/corpus.toml). A section the
data cannot support says why in one line (a depth-indexed field log has no WOB steps:
it gets the per-depth-interval table instead).

OUT may hold an earlier report (its files are replaced); another non-empty
folder is refused. The configuration file is TOML; its keys are documented in
reports.config (an unknown key is an error).
"""


# The sample campaign carries one drill-off effect, cutter wear with the depth drilled
# (`bitrock synth --list-effects`), so that the report's validation loop has an effect to
# find in the demo and shows its held-out error before and after.
DEMO_EFFECTS = ("bit_wear",)

DEMO_EPILOG = """\
With --real: reports the real sample set shipped in examples/real (5 UTFSM and 4
UTFPR MR-damper tests, 2 lab-earthquake AE events, the NGI sieve workbook; sources,
licences and SHA-256 in examples/real/MANIFEST.json) into OUT/report/.

Otherwise: writes OUT/campaign (the virtual-lab sample campaign, seed 0, effect bit_wear,
with its manifest.json of ground truth), OUT/inventory.csv (one row per record: the
campaign index), OUT/inventory.json (the `bitrock inspect --json` document of
OUT/campaign) and OUT/report/ (report.html, tables/, figures/, provenance.json:
see `bitrock report --help`).
"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "report", help="write the full HTML report of a campaign folder",
        description="Load a campaign folder, run every analysis its data allows and write "
                    "a self-contained, reproducible report.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("campaign", metavar="CAMPAIGN", help="campaign folder")
    p.add_argument("out", metavar="OUT", help="output folder")
    p.add_argument("--config", metavar="FILE", default=None,
                   help="TOML configuration (see reports.config for the keys)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=_report)

    p = subparsers.add_parser(
        "demo", help="generate, inspect and report the bundled sample campaign",
        description="The main job on bundled sample data: generate the virtual-lab "
                    "sample campaign (seed 0), inspect it, write an inventory and the "
                    "full report of the campaign.",
        epilog=DEMO_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out", metavar="OUT", help="output folder")
    p.add_argument("--size", choices=("thesis", "small"), default="thesis",
                   help="campaign size (default thesis; small: a quick look)")
    p.add_argument("--real", action="store_true",
                   help="report the real sample set shipped in examples/real (measured "
                        "MR-damper tests of two labs, lab-earthquake AE events, a soil-lab "
                        "sieve workbook) instead of generating the virtual-lab campaign")
    p.add_argument("--samples", metavar="DIR", default=None,
                   help="with --real: the sample folder (default: examples/real of this "
                        "source tree)")
    p.add_argument("--quiet", action="store_true", help="no progress messages")
    p.set_defaults(func=_demo)


def _report(args) -> int:
    from .report import build_report
    res = build_report(args.campaign, args.out, args.config, progress=not args.no_progress,
                       argv=["bitrock", *sys.argv[1:]] if sys.argv[1:2] == ["report"]
                       else None)
    _print_report(res)
    return 0


def real_samples_dir(samples=None):
    """The shipped real sample set: ``samples`` if given, else ``examples/real`` beside
    the ``reports`` package (a source checkout or an editable install).

    Raises
    ------
    InputError
        The folder is missing or holds no MANIFEST.json (an installed wheel does not ship
        the examples: pass ``--samples`` the examples/real folder of a clone).
    """
    from pathlib import Path

    from labdata.errors import InputError
    d = Path(samples) if samples else Path(__file__).resolve().parent.parent / "examples" / "real"
    if not (d / "MANIFEST.json").is_file():
        raise InputError(f"{d}: the real sample set is not there (no MANIFEST.json); it "
                         "ships with the source tree (examples/real): install bitrock "
                         "editable from a clone, or pass --samples PATH/examples/real")
    return d


def _demo_real(args) -> int:
    import json
    from pathlib import Path

    from labdata.errors import InputError

    from .report import build_report
    samples = real_samples_dir(args.samples)
    out = Path(args.out)
    if out.exists() and any(out.iterdir()) and not (out / "report").is_dir():
        raise InputError(f"{out}: folder is not empty and holds no earlier demo (report/); "
                         "choose a new or empty folder")
    out.mkdir(parents=True, exist_ok=True)
    man = json.loads((samples / "MANIFEST.json").read_text(encoding="utf-8"))
    if not args.quiet:
        print(f"bitrock demo --real: {len(man['files'])} shipped files in {samples} "
              f"(sources and SHA-256 in MANIFEST.json); report ...", file=sys.stderr)
    res = build_report(samples, out / "report", None, progress=not args.quiet,
                       argv=["bitrock", *sys.argv[1:]] if sys.argv[1:2] == ["demo"]
                       else None)
    _print_report(res)
    print("key results:")
    for line in res.highlights:
        print(f"  {line}")
    return 0


def _demo(args) -> int:
    from pathlib import Path

    from labdata.cli import print_demo_summary, run_demo
    if args.real:
        return _demo_real(args)
    if args.samples:
        from labdata.errors import InputError
        raise InputError("--samples: only with --real")

    from .report import run_demo_report
    result = run_demo(args.out, progress=not args.quiet, size=args.size,
                      effects=DEMO_EFFECTS)
    print_demo_summary(result)
    if not args.quiet:
        print("bitrock demo: report of the sample campaign ...", file=sys.stderr)
    res = run_demo_report(result["campaign_dir"], Path(args.out) / "report",
                          progress=not args.quiet)
    _print_report(res)
    return 0


def _print_report(res) -> None:
    print(f"report: {res.html}")
    print(f"tables: {len(res.tables)} in {res.out_dir / 'tables'}; figures: "
          f"{len(res.figures)} in {res.out_dir / 'figures'}; provenance: {res.provenance}")
    for s in res.sections:
        print(f"  {s.key:<11} {s.status}")
    if res.failures:
        print(f"{len(res.failures)} file(s) failed to load (listed in the inventory section)")
    for g in res.gaps:
        print(f"not available: {g}")
