"""The labdata commands of ``bitrock``: inspect, synth, demo, and the error policy."""
from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import io
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from reports.cli import main

REAL_MODULES = ("labdata.io", "labdata.campaign", "labdata.virtuallab.actuator",
                "labdata.virtuallab.drilloff", "labdata.virtuallab.cuttings",
                "labdata.virtuallab.ae")


def _missing(names):
    out = []
    for name in names:
        try:
            if importlib.util.find_spec(name) is None:
                out.append(name)
        except ModuleNotFoundError:
            out.append(name)
    return out


needs_loaders = pytest.mark.skipif(bool(_missing(["labdata.io", "labdata.campaign"])),
                                   reason="labdata.io / labdata.campaign missing")
needs_lab = pytest.mark.skipif(bool(_missing(REAL_MODULES)),
                               reason=f"missing: {', '.join(_missing(REAL_MODULES))}")


def _digests(folder: Path) -> dict[str, str]:
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """``bitrock demo OUT --size small``: exit code, stdout, stderr and the output folder."""
    if _missing(REAL_MODULES):
        pytest.skip(f"missing: {', '.join(_missing(REAL_MODULES))}")
    out, err = io.StringIO(), io.StringIO()
    folder = tmp_path_factory.mktemp("cli") / "demo"
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["demo", str(folder), "--size", "small"])
    return rc, out.getvalue(), err.getvalue(), folder


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    """The small seed-0 campaign (shared with tests/labdata/test_virtuallab.py); read only."""
    if _missing(REAL_MODULES):
        pytest.skip(f"missing: {', '.join(_missing(REAL_MODULES))}")
    from labdata.virtuallab import generate_campaign, read_manifest
    out = tmp_path_factory.getbasetemp() / "vlab-small-seed0"
    if (out / "manifest.json").is_file():
        return out, read_manifest(out)
    return out, generate_campaign(out, seed=0, size="small", overwrite=True)


def test_help_lists_the_commands(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for command in ("inspect", "synth", "demo"):
        assert f"    {command} " in out


def test_inspect_help_documents_every_json_field(capsys):
    with pytest.raises(SystemExit):
        main(["inspect", "--help"])
    out = capsys.readouterr().out
    for field in ("inspect_version", "records", "kind", "path", "name", "format", "sha256",
                  "meta", "channels", "rows", "traces", "duration_s", "sampling_rate_hz", "qc",
                  "n_qc_errors", "n_qc_warnings", "failures", "manifest", "summary"):
        assert f"{field} " in out or f"{field}\n" in out or f"{field}," in out, field


def test_missing_path_is_one_line_without_traceback():
    exe = shutil.which("bitrock")
    cmd = [exe] if exe else [sys.executable, "-m", "reports.cli"]
    res = subprocess.run(cmd + ["inspect", "/nonexistent/bitrock-file.csv"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr
    assert lines[0] == ("bitrock inspect: error: /nonexistent/bitrock-file.csv: "
                        "no such file or folder")


def test_synth_needs_an_output_folder(capsys):
    rc, out, err = _run(capsys, "synth")
    assert rc == 2
    assert "OUT (the output folder) is required unless --list-effects" in err


@needs_lab
def test_synth_writes_the_campaign(capsys, tmp_path):
    rc, out, err = _run(capsys, "synth", tmp_path / "c", "--seed", 3, "--size", "small",
                        "--kind", "drilloff", "sieve", "--jobs", 1)
    assert rc == 0, err
    manifest = json.loads((tmp_path / "c" / "manifest.json").read_text())
    assert manifest["seed"] == 3 and manifest["size"] == "small"
    assert manifest["kinds"] == ["drilloff", "sieve"]
    assert {f["kind"] for f in manifest["files"]} == {"drilloff", "sieve"}
    assert f"wrote {len(manifest['files'])} records" in out
    rc, out, err = _run(capsys, "synth", tmp_path / "c", "--size", "small", "--kind", "sieve")
    assert rc == 2 and "output folder is not empty" in err
    rc, out, err = _run(capsys, "synth", tmp_path / "c", "--size", "small", "--kind", "sieve",
                        "--overwrite", "--quiet")
    assert rc == 0 and not (tmp_path / "c" / "drilloff").exists() and err == ""
    rc, out, err = _run(capsys, "synth", tmp_path / "d", "--jobs", 0)
    assert rc == 2 and "jobs: expected a positive integer, got 0" in err


@needs_lab
def test_synth_effects(capsys, tmp_path):
    from labdata.virtuallab import available_effects
    effects = available_effects()
    rc, out, err = _run(capsys, "synth", "--list-effects")
    assert rc == 0
    for e in effects.values():
        assert e.name in out
    rc, out, _ = _run(capsys, "synth", "--list-effects", "--json")
    assert [e["name"] for e in json.loads(out)] == sorted(effects)
    rc, out, err = _run(capsys, "synth", tmp_path / "c", "--effect", "no_such_effect")
    assert rc == 2
    assert "unknown effect 'no_such_effect'; valid effects:" in err
    assert all(name in err for name in effects)
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    name = sorted(effects)[0]
    rc, out, err = _run(capsys, "synth", tmp_path / "e", "--size", "small", "--effect", name,
                        "--kind", *effects[name].kinds)
    assert rc == 0, err
    assert json.loads((tmp_path / "e" / "manifest.json").read_text())["effects"] == [name]


@needs_lab
def test_inspect_lists_every_record_of_the_sample_campaign(capsys, sample):
    out_dir, manifest = sample
    rc, out, err = _run(capsys, "inspect", out_dir, "--json", "--strict")
    doc = json.loads(out)
    assert rc == (0 if doc["summary"]["qc_errors"] == 0 else 2), err
    assert doc["failures"] == [] and doc["manifest"]["problems"] == []
    by_path = {e["path"]: e for e in doc["records"]}
    assert sorted(by_path) == sorted(f["path"] for f in manifest["files"])
    for f in manifest["files"]:
        e = by_path[f["path"]]
        assert e["kind"] == f["kind"] and e["sha256"] == f["sha256"]
        for key in ("element", "frequency_hz", "amplitude_mm", "preload_kn", "compliance",
                    "dry_mass_g", "gain_db", "trigger_v", "run"):
            if key in f["meta"]:
                want = f["meta"][key]
                if isinstance(want, (int, float)) and not isinstance(want, bool):
                    assert e["meta"][key] == pytest.approx(want, rel=1e-9), (f["path"], key)
                else:  # text metadata (element, compliance) must match exactly
                    assert e["meta"][key] == want, (f["path"], key)
        if f["kind"] == "ae":
            assert e["traces"] == f["traces"] and e["rows"] is None
            assert e["sampling_rate_hz"] == 1e7 and e["duration_s"] > 0
        else:
            assert e["rows"] == f["rows"] and e["traces"] is None
            assert e["channels"] == f["channels"], f["path"]
        if f["kind"] in ("actuator", "drilloff"):
            assert e["duration_s"] > 0
        if f["kind"] == "sieve":
            assert e["duration_s"] is None
    assert doc["summary"]["by_kind"] == {k: n for k, n in sorted(manifest["counts"].items())}
    from labdata.cli import format_inspection
    body = format_inspection(doc).splitlines()  # what `bitrock inspect` prints (tested below)
    for f in manifest["files"]:
        row = next(line for line in body if line.rstrip().endswith(f["path"]))
        assert row.split()[0] == f["kind"]


@needs_lab
def test_inspect_one_file_prints_its_metadata(capsys, sample):
    out_dir, manifest = sample
    f = next(f for f in manifest["files"] if f["kind"] == "actuator")
    rc, out, _ = _run(capsys, "inspect", out_dir / f["path"])
    assert rc == 0
    assert f"  frequency_hz: {f['meta']['frequency_hz']}" in out
    assert "channels: " in out and "time_s" in out


_GOOD_ACTUATOR = """\
# element: spring
# rings: 6
# frequency_hz: 7
# amplitude_mm: 1.5
# preload_kn: 15
# sample_rate_hz: 2000
time_s,displacement_mm,force_kN
"""


def _good_actuator_text(n=400):
    t = np.arange(n) / 2000.0
    x = 1.5 * np.sin(2 * np.pi * 7 * t)
    rows = "".join(f"{a:.6f},{b:.6f},{15 + 2 * b:.6f}\n" for a, b in zip(t, x))
    return _GOOD_ACTUATOR + rows


@pytest.fixture
def corrupt_folder(tmp_path):
    d = tmp_path / "corrupt"
    d.mkdir()
    (d / "good.csv").write_text(_good_actuator_text())
    text = _good_actuator_text()
    (d / "truncated.csv").write_text(text[: text.index("time_s") + 40])  # cut inside row 1
    rng = np.random.default_rng(1)
    garbage = rng.integers(0, 256, 4096, dtype=np.uint8).tobytes()
    for suffix in (".csv", ".tdms", ".mseed"):
        (d / f"garbage{suffix}").write_bytes(garbage)
    (d / "empty.csv").write_text("")
    (d / "unknown_unit.csv").write_text(_good_actuator_text().replace("force_kN", "force_lbs"))
    return d


@needs_loaders
def test_inspect_reports_each_corrupt_file_and_exits_0(capsys, corrupt_folder):
    rc, out, err = _run(capsys, "inspect", corrupt_folder, "--json")
    assert rc == 0, err
    doc = json.loads(out)
    failed = {f["path"]: f["message"] for f in doc["failures"]}
    assert sorted(failed) == ["empty.csv", "garbage.csv", "garbage.mseed", "garbage.tdms",
                              "truncated.csv", "unknown_unit.csv"]
    # Each failure says why, with the place where the loader knows it.
    reasons = {"empty.csv": r"empty", "garbage.csv": r"binary|not a text",
               "garbage.tdms": r"not a TDMS file", "garbage.mseed": r"not a waveform format",
               "truncated.csv": r"line \d+\b.*truncat",
               "unknown_unit.csv": r"force_lbs.*unknown unit 'lbs'"}
    for name, pattern in reasons.items():
        assert re.search(pattern, failed[name], re.IGNORECASE), (name, failed[name])
    assert [e["path"] for e in doc["records"]] == ["good.csv"]
    good = doc["records"][0]
    assert good["kind"] == "actuator" and good["meta"]["frequency_hz"] == 7
    assert good["duration_s"] == pytest.approx(399 / 2000.0)
    rc, text, _ = _run(capsys, "inspect", corrupt_folder)
    assert rc == 0 and "FAILURES (6):" in text
    for name, message in failed.items():
        assert f"  {name}: {message}" in text.splitlines()


@needs_loaders
def test_inspect_strict_exits_2_on_corrupt_files(capsys, corrupt_folder):
    rc, out, err = _run(capsys, "inspect", corrupt_folder, "--strict")
    assert rc == 2
    assert "strict: 6 failure(s)" in err and "Traceback" not in err
    rc, out, err = _run(capsys, "inspect", corrupt_folder / "empty.csv", "--strict", "--json")
    assert rc == 2 and json.loads(out)["failures"][0]["path"].endswith("empty.csv")
    # one FILE that cannot be read is an error: exit 2, the reason on stderr, no traceback
    rc, out, err = _run(capsys, "inspect", corrupt_folder / "empty.csv")
    assert rc == 2 and "FAILURES (1):" in out
    assert re.fullmatch(r"bitrock inspect: error: \S*empty\.csv: empty file\n", err), err


@needs_lab
def test_inspect_strict_flags_a_changed_campaign_file(capsys, sample, tmp_path):
    out_dir, manifest = sample
    copy = tmp_path / "copy"
    shutil.copytree(out_dir, copy, ignore=shutil.ignore_patterns("ae"))  # AE: bulky
    f = next(f for f in manifest["files"] if f["kind"] == "drilloff" and f["format"] == "csv")
    with open(copy / f["path"], "a") as fh:
        fh.write("\n")
    rc, out, err = _run(capsys, "inspect", copy, "--json", "--strict")
    doc = json.loads(out)
    assert rc == 2
    missing = [{"path": p, "problem": "listed in the manifest but missing"}
               for e in manifest["files"] if e["kind"] == "ae"
               for p in (e["path"], e["sidecar"]["path"])]
    assert sorted(doc["manifest"]["problems"], key=lambda p: p["path"]) == sorted(
        missing + [{"path": f["path"], "problem": "SHA-256 differs from the manifest (file "
                                                  "changed)"}], key=lambda p: p["path"])
    assert doc["summary"]["failures"] == 0 and doc["summary"]["manifest_problems"] == len(
        doc["manifest"]["problems"])


@needs_lab
def test_demo_writes_the_inventory(demo):
    rc, out, err, folder = demo
    assert rc == 0, err
    manifest = json.loads((folder / "campaign" / "manifest.json").read_text())
    assert manifest["seed"] == 0 and manifest["size"] == "small"
    inventory = pd.read_csv(folder / "inventory.csv")
    assert len(inventory) == len(manifest["files"])
    assert sorted(inventory["kind"]) == sorted(f["kind"] for f in manifest["files"])
    doc = json.loads((folder / "inventory.json").read_text())
    assert doc["summary"]["records"] == len(manifest["files"])
    assert doc["summary"]["failures"] == 0 and doc["manifest"]["problems"] == []
    assert f"{len(manifest['files'])} records" in out and "inventory.csv" in out
    assert [line.split("]")[0] for line in err.splitlines()][:4] == [
        "bitrock demo: [1/3", "bitrock demo: [2/3", "bitrock demo: [3/3",
        "bitrock demo: report of the sample campaign ..."]
    assert (folder / "report" / "report.html").is_file() and "report:" in out



def test_closed_output_pipe_is_not_an_internal_error(monkeypatch, capsys):
    # `bitrock ... | head -1`: the reader went away; that is not a bug of ours
    import labdata.cli
    from reports.cli import main

    def writes_into_a_closed_pipe(args):
        raise BrokenPipeError(32, "Broken pipe")
    monkeypatch.setattr(labdata.cli, "_cmd_inspect", writes_into_a_closed_pipe)
    stdout = sys.stdout
    try:
        rc = main(["inspect", "tests/data"])
    finally:
        sys.stdout = stdout
    assert rc == 0
    assert "internal error" not in capsys.readouterr().err


# ----------------------------------------------------------------------------- --format

from tests.conftest import REAL_DATA, needs_real  # noqa: E402

PROFILES = Path(__file__).resolve().parents[1] / "examples" / "real" / "profiles"


def test_every_command_that_reads_data_takes_format(capsys):
    from reports.cli import DATA_COMMANDS, _subcommand, build_parser
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    found = 0
    for words in DATA_COMMANDS:
        p = _subcommand(sub, words)
        if p is None:  # a package that is not installed
            continue
        found += 1
        assert "--format" in p._option_string_actions, words
        assert "format profile" in p.format_help(), words
    assert found >= 6  # inspect, damper analyze/surface, drilloff, sieve, report at least
    for words in (("synth",), ("demo",)):  # these do not read lab files
        p = _subcommand(sub, words)
        assert p is None or "--format" not in p._option_string_actions


@needs_real
@pytest.mark.parametrize("folder, profile, n", [("mr_damper_utfsm", "utfsm.toml", 30),
                                                ("mr_damper_utfpr", "utfpr.toml", 82)])
def test_inspect_each_real_actuator_file_with_format(capsys, folder, profile, n):
    files = sorted(f for f in (REAL_DATA / "actuator" / folder).iterdir()
                   if f.suffix in (".txt", ".mat") and f.name != "boucwen_parameters.mat")
    assert len(files) == n
    for f in files:
        rc, out, err = _run(capsys, "inspect", f, "--format", PROFILES / profile, "--json")
        assert rc == 0, (f.name, err)
        doc = json.loads(out)
        assert doc["failures"] == [] and len(doc["records"]) == 1
        e = doc["records"][0]
        assert e["kind"] == "actuator"
        assert e["channels"] == ["time_s", "displacement_mm", "force_kN", "velocity_mm_s"]
        assert e["units"] == {"time_s": "s", "displacement_mm": "mm", "force_kN": "kN",
                              "velocity_mm_s": "mm_s"}
        assert e["profile"]["path"].endswith(profile)
    # the text listing of one file names kind, channels, units and the profile
    rc, out, err = _run(capsys, "inspect", files[0], "--format", PROFILES / profile)
    assert rc == 0 and out.splitlines()[3].startswith(f"actuator  {files[0].stem}  ")
    assert "  channels: time_s, displacement_mm, force_kN, velocity_mm_s" in out
    assert "  units: time_s [s], displacement_mm [mm], force_kN [kN], velocity_mm_s [mm_s]" \
        in out
    assert f"  format profile: {PROFILES / profile}, files[" in out


@needs_real
def test_a_real_headerless_file_without_its_profile_exits_2_with_the_reason(capsys):
    f = REAL_DATA / "actuator" / "mr_damper_utfsm" / "10mm1Hz0A.txt"
    rc, out, err = _run(capsys, "inspect", f)
    assert rc == 2 and "Traceback" not in err
    assert err.startswith(f"bitrock inspect: error: {f}: line 1: the first row after the "
                          f"metadata holds numbers")
    assert "format profile" in err


def test_a_bad_profile_is_one_line_without_traceback(capsys, tmp_path):
    data = tmp_path / "2mm5Hz0A.txt"
    data.write_text("0 1 2 3\n0.01 1 2 3\n")
    prof = tmp_path / "bad.toml"
    prof.write_text('[[files]]\nkind = "actuator"\n[files.columns]\n0 = "tiem_s"\n')
    for argv in (["inspect", data], ["damper", "analyze", data], ["damper", "surface", data],
                 ["drilloff", data], ["sieve", data], ["acoustic", data], ["loop", tmp_path],
                 ["report", tmp_path, tmp_path / "out"]):
        rc, out, err = _run(capsys, *argv, "--format", prof)
        assert rc == 2 and "Traceback" not in err, argv
        lines = err.strip().splitlines()
        assert len(lines) == 1, (argv, err)
        assert re.match(rf"bitrock \w+: error: {re.escape(str(prof))}: format profile: "
                        rf"files\[1\]: columns\.0 = 'tiem_s': unknown quantity", lines[0]), err


@needs_real
def test_format_reaches_the_damper_command(capsys):
    f = REAL_DATA / "actuator" / "mr_damper_utfsm" / "10mm1Hz1A.txt"
    rc, out, err = _run(capsys, "damper", "analyze", f, "--json", "--format",
                        PROFILES / "utfsm.toml")
    assert rc == 0, err
    doc = json.loads(out)
    assert doc["failures"] == [] and len(doc["records"]) == 1


def test_a_folder_profile_is_found_by_inspect(capsys, tmp_path):
    d = tmp_path / "lab"
    d.mkdir()
    t = np.arange(400) / 200.0
    (d / "run_7Hz.dat.txt").write_text("".join(
        f"{a:.4f};{np.sin(2 * np.pi * 7 * a):.5f};{100 * np.cos(2 * np.pi * 7 * a):.3f}\n"
        .replace(".", ",") for a in t))
    (d / "bitrock-format.toml").write_text(
        '[[files]]\nglob = "run_*.txt"\nkind = "actuator"\nheader = false\n'
        'name_pattern = "run_{frequency_hz}Hz.dat.txt"\n'
        '[files.columns]\n0 = "time_s"\n1 = "displacement_mm"\n2 = "force_N"\n')
    rc, out, err = _run(capsys, "inspect", d, "--json")
    assert rc == 0, err
    doc = json.loads(out)
    assert doc["failures"] == [] and [e["path"] for e in doc["records"]] == ["run_7Hz.dat.txt"]
    e = doc["records"][0]
    assert e["meta"]["frequency_hz"] == 7.0 and e["meta"]["sample_rate_hz"] == 200.0
    assert e["format"] == "ssv" and e["rows"] == 400
