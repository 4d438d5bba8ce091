"""A small virtual-lab campaign and its full report, built once per test session."""
import shutil

import pytest


@pytest.fixture(scope="session")
def small_campaign(tmp_path_factory):
    """A 'small' virtual-lab campaign (seed 0); skipped if the virtual lab is incomplete."""
    try:
        from labdata.virtuallab import GeneratorMissingError, generate_campaign
    except ImportError as exc:  # pragma: no cover - depends on the tree's state
        pytest.skip(f"labdata.virtuallab not importable yet: {exc}")
    out = tmp_path_factory.mktemp("reports") / "campaign"
    try:
        generate_campaign(out, seed=0, size="small")
    except GeneratorMissingError as exc:  # pragma: no cover
        pytest.skip(f"virtual lab incomplete: {exc}")
    return out


@pytest.fixture(scope="session")
def full_report(small_campaign, tmp_path_factory):
    """The default report of the small campaign (every section)."""
    from reports.report import build_report
    out = tmp_path_factory.mktemp("reports") / "report"
    return build_report(small_campaign, out, progress=False)


@pytest.fixture(scope="session")
def corrupt_campaign(small_campaign, tmp_path_factory):
    """The small campaign plus a truncated CSV, a garbage file, a file named like a script
    tag, and a sieve result whose metadata holds HTML."""
    d = tmp_path_factory.mktemp("reports") / "corrupt"
    shutil.copytree(small_campaign, d)
    src = (d / "drilloff" / "00_run-01.csv").read_bytes()
    (d / "drilloff" / "90_truncated.csv").write_bytes(src[:len(src) // 2])
    (d / "garbage.csv").write_bytes(bytes(range(256)) * 8)
    (d / "<script>alert(2).csv").write_bytes(b"\x00\x01\x02 not a lab file")
    (d / "sieve" / "99_evil.csv").write_text(
        "# sample: <script>alert(1)</script>\n# run: run-99\n# wob_kn: 3.0\n"
        "# compliance: <b>bold</b>\n# dry_mass_g: 20.0\naperture_um,retained_g\n"
        "2000.0,0.0\n850.0,0.5\n420.0,2.0\n160.0,6.0\n75.0,5.0\n37.0,3.0\n0.0,3.4\n",
        encoding="utf-8")
    return d
