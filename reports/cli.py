"""The ``bitrock`` command line.

Each package contributes its sub-commands through a ``register(subparsers)``
function in its own ``cli`` module; this module assembles them and owns the
error policy: a user error (any `labdata.errors.BitrockError`, a
``dem.errors.DemError``, a missing file) prints one line on stderr, without a
traceback, and exits with status 2. An unexpected failure exits with status 3
and says how to get the traceback (``--traceback``).
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys

from labdata.errors import BitrockError

# Packages whose cli module adds sub-commands, in --help order.
_COMMAND_MODULES = ("labdata.cli", "damper.cli", "acoustic.cli", "labdata.analysis_cli",
                    "dem.cli", "reports.validation_cli", "reports.commands")

# Every command that reads lab data files, as the words typed after ``bitrock``: each gets
# ``--format FILE``, a format profile (labdata.io.profile) that every loader uses while the
# command runs, for files that do not name their columns. Commands not installed are
# skipped; one that already defines --format itself is left alone.
DATA_COMMANDS = (("inspect",), ("damper", "analyze"), ("damper", "surface"), ("acoustic",),
                 ("drilloff",), ("sieve",), ("loop",), ("report",))

FORMAT_HELP = ("format profile (TOML) saying what the columns of headerless or foreign-named "
               "files hold, their units and the metadata in their names; default: "
               "bitrock-format.toml in the data folder or a folder above (see "
               "labdata.io.profile)")

EXIT_OK, EXIT_USER_ERROR, EXIT_INTERNAL = 0, 2, 3


def _user_errors() -> tuple[type[BaseException], ...]:
    errs: list[type[BaseException]] = [BitrockError, FileNotFoundError, IsADirectoryError,
                                       NotADirectoryError, PermissionError]
    try:
        from dem.errors import DemError
        errs.append(DemError)
    except ImportError:
        pass
    return tuple(errs)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bitrock",
        description="bitrock: bit-rock interaction research suite (lab data, dampers, "
                    "acoustic emission, DEM, validation loop, reports).")
    parser.add_argument("--version", action="version", version=f"bitrock {_version()}")
    parser.add_argument("--traceback", action="store_true",
                        help="show the Python traceback of an unexpected error")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for modname in _COMMAND_MODULES:
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name == modname:
                continue
            raise
        mod.register(sub)
    for words in DATA_COMMANDS:
        p = _subcommand(sub, words)
        if p is not None and "--format" not in p._option_string_actions:
            p.add_argument("--format", metavar="FILE", dest="format_profile", default=None,
                           help=FORMAT_HELP)
    return parser


def _subcommand(sub, words):
    """The parser of ``bitrock WORD [WORD ...]``, or None where it is not installed."""
    p = sub.choices.get(words[0])
    for w in words[1:]:
        if p is None:
            return None
        subs = [a for a in p._actions if isinstance(a, argparse._SubParsersAction)]
        p = subs[0].choices.get(w) if subs else None
    return p


def _run(args):
    """Run the command, within the --format profile when one was given."""
    path = getattr(args, "format_profile", None)
    if not path:
        return args.func(args)
    from labdata.io.profile import load_profile, use_profile
    with use_profile(load_profile(path)):
        return args.func(args)


def _version() -> str:
    try:
        from importlib.metadata import version
        return version("bitrock")
    except Exception:  # not installed (running from a checkout)
        return "0+unknown"


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_OK
    try:
        rc = _run(args)
    except _user_errors() as exc:
        msg = str(exc)
        if isinstance(exc, OSError) and exc.filename:
            msg = f"{exc.filename}: {exc.strerror or exc}"
        print(f"bitrock {args.command}: error: {msg}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("bitrock: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (``bitrock inspect ... | head``): not an error of ours
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass
        return EXIT_OK
    except Exception as exc:  # an unexpected failure is a bug: say so plainly
        if args.traceback:
            raise
        print(f"bitrock {args.command}: internal error: {type(exc).__name__}: {exc} "
              "(run with --traceback and report it)", file=sys.stderr)
        return EXIT_INTERNAL
    return EXIT_OK if rc is None else int(rc)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
