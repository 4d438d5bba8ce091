"""The real sample set shipped in examples/real: files match their manifest, licences sit
beside the data, and the folder loads without --format (each folder carries its profile)."""
import hashlib
import json
import subprocess
from pathlib import Path

import pytest

from tests.conftest import REAL_DATA, needs_real

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "examples" / "real"
MANIFEST = json.loads((SAMPLES / "MANIFEST.json").read_text(encoding="utf-8"))
FILES = {f["file"]: f for f in MANIFEST["files"]}


def _sha(p):
    return hashlib.sha256(p.read_bytes()).hexdigest()


@pytest.mark.parametrize("rel", sorted(FILES))
def test_shipped_file_matches_manifest(rel):
    p, row = SAMPLES / rel, FILES[rel]
    assert p.is_file(), f"{rel} is in MANIFEST.json but not shipped"
    assert p.stat().st_size == row["bytes"]
    assert _sha(p) == row["sha256"], f"{rel}: SHA-256 differs from MANIFEST.json"
    assert row["licence"] in ("MIT", "BSD-3-Clause")
    assert row["repository"] and row["path"]


def test_every_shipped_file_is_listed_and_small():
    data = [p for p in SAMPLES.rglob("*") if p.is_file() and "__pycache__" not in p.parts
            and p.parts[len(SAMPLES.parts)] != "profiles"
            and p.name not in ("MANIFEST.json", "make_manifest.py", "README.md")]
    assert {p.relative_to(SAMPLES).as_posix() for p in data} == set(FILES)
    assert sum(p.stat().st_size for p in data) < 5_000_000  # the limit


def test_each_source_folder_has_its_licence_and_attribution():
    folders = {Path(r).parent for r, f in FILES.items() if f["licence"] == "MIT"}
    assert len(folders) == 4
    for d in folders:
        assert (SAMPLES / d / "LICENSE").is_file() and (SAMPLES / d / "ATTRIBUTION.md").is_file()
        lic = FILES[(d / "LICENSE").as_posix()]
        assert "MIT License" in (SAMPLES / d / "LICENSE").read_text(encoding="utf-8")
        assert lic["licence"] == "MIT"
    # MIT only: the Volve logs (Equinor's licence) are not shipped
    assert not any("volve" in r.lower() or r.upper().endswith(".LAS") for r in FILES)


def test_git_tracks_the_samples():
    """A .gitignore rule must not drop the data from a clone."""
    try:
        out = subprocess.run(["git", "check-ignore", *[str(SAMPLES / r) for r in FILES]],
                             cwd=ROOT, capture_output=True, text=True, timeout=30)
    except FileNotFoundError:
        pytest.skip("git not installed")
    if out.returncode == 128:
        pytest.skip(f"not a git checkout: {out.stderr.strip()}")
    assert out.stdout.strip() == "", f"ignored by git: {out.stdout}"


@needs_real
@pytest.mark.parametrize("rel", sorted(r for r, f in FILES.items()
                                       if f["repository"] != "bitrock"))
def test_shipped_copy_is_the_corpus_file(rel):
    """Independent reference: the corpus's own MANIFEST.json (sha256 and source)."""
    corpus = {f["file"]: f for f in json.loads(
        (REAL_DATA / "MANIFEST.json").read_text(encoding="utf-8"))["files"]}
    assert corpus[rel]["sha256"] == FILES[rel]["sha256"]
    assert corpus[rel]["source"] == f"{FILES[rel]['repository']}@{FILES[rel]['commit']}"


def test_sample_folder_loads_without_format():
    from labdata.campaign import load_campaign
    camp = load_campaign(SAMPLES)
    assert camp.failures == []
    kinds = camp.index["kind"].value_counts().to_dict()
    assert kinds == {"actuator": 9, "ae": 2, "sieve": 1}
    by_name = {Path(r.source).name: r for r in camp.records}
    # the conditions come from the file names through the folder's bitrock-format.toml
    assert by_name["10mm1Hz1A.txt"].meta["current_a"] == pytest.approx(1.0)
    assert by_name["5mm3Hz0x5A.txt"].meta["frequency_hz"] == pytest.approx(3.0)
    assert by_name["ensaio.B.1.mat"].meta["coil_voltage_v"] == pytest.approx(1.98)
