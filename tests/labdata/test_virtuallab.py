"""The virtual lab's orchestration: random streams, effects, file layout, manifest, round trips.

Two layers:

- the orchestration alone, with small fake generator modules injected in ``sys.modules``
  (so these tests do not depend on the physics of the real generators);
- the real campaign (``labdata.virtuallab.actuator``/``drilloff``/``cuttings``/``ae``),
  read back with `labdata.io` and compared with the manifest's ground truth.
"""
from __future__ import annotations

import hashlib
import importlib.util
import json
import sys
import time
import types
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from labdata.errors import InputError
from labdata.records import ActuatorRecord, AEHits, DrillOffLog, SieveResult
from labdata.virtuallab import (GeneratorMissingError, available_effects, generate_campaign,
                                read_manifest, resolve_effects, spawn_streams, verify_manifest)
from labdata.virtuallab.campaign import _normalise_xlsx
from labdata.virtuallab.rng import check_seed

G0_KN_PER_KGF = 9.80665e-3
REAL_MODULES = ("labdata.io", "labdata.virtuallab.actuator", "labdata.virtuallab.drilloff",
                "labdata.virtuallab.cuttings", "labdata.virtuallab.ae")


def _missing(names):
    out = []
    for name in names:
        try:
            if importlib.util.find_spec(name) is None:
                out.append(name)
        except ModuleNotFoundError:
            out.append(name)
    return out


needs_io = pytest.mark.skipif(bool(_missing(["labdata.io"])), reason="labdata.io missing")
needs_lab = pytest.mark.skipif(bool(_missing(REAL_MODULES)),
                               reason=f"missing: {', '.join(_missing(REAL_MODULES))}")


def _digests(folder: Path) -> dict[str, str]:
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


# ----------------------------------------------------------------------------- random streams

def test_streams_are_independent_and_reproducible():
    a, b = spawn_streams(7), spawn_streams(7)
    draws = {k: a[k].random(4) for k in a}
    for k in b:
        np.testing.assert_array_equal(draws[k], b[k].random(4))
    # Four different streams, and a different seed gives different streams.
    assert len({tuple(v) for v in draws.values()}) == 4
    assert not np.array_equal(draws["actuator"], spawn_streams(8)["actuator"].random(4))
    assert list(a) == ["actuator", "drilloff", "sieve", "ae"]


def test_stream_of_a_kind_does_not_depend_on_draws_in_another():
    a, b = spawn_streams(3), spawn_streams(3)
    a["actuator"].random(10_000)  # an effect that draws more numbers in one kind ...
    np.testing.assert_array_equal(a["drilloff"].random(5), b["drilloff"].random(5))


@pytest.mark.parametrize("bad", [-1, 1.5, "3", True, None])
def test_bad_seed(bad):
    with pytest.raises(InputError, match=r"seed: expected a non-negative integer, got"):
        check_seed(bad)


# ----------------------------------------------------------------------------- fake lab

def _fake_modules():
    """Tiny generators with the real interface, so the orchestration is tested alone."""
    act = types.ModuleType("labdata.virtuallab.actuator")
    act.EFFECTS = {"stiffening": "cubic spring term", "shared": "an effect in two kinds"}

    def gen_act(rng, effects=frozenset(), size="thesis"):
        out = []
        for i in range(5 if size == "small" else 12):
            t = np.arange(200) / 2000.0
            x = 1.5 * np.sin(2 * np.pi * 7 * t) + rng.normal(0, 0.01, t.size)
            f = 15 + 2.0 * x + (0.1 * x ** 3 if "stiffening" in effects else 0)
            meta = {"element": "spring", "rings": 6, "frequency_hz": 7.0, "amplitude_mm": 1.5,
                    "preload_kn": 15.0, "sample_rate_hz": 2000.0}
            out.append((ActuatorRecord(pd.DataFrame({"time_s": t, "displacement_mm": x,
                                                     "force_kN": f}), meta),
                        {"stiffness_kN_per_mm": 2.0, "index": i}))
        return out
    act.generate_actuator_campaign = gen_act

    dri = types.ModuleType("labdata.virtuallab.drilloff")
    dri.EFFECTS = {"shared": "an effect in two kinds", "stick_slip": "rpm oscillation"}
    dri.plan_lab_runs = lambda size="thesis": [
        {"run": f"run-{j:02d}", "compliance": c, "wob_kg": 220.2 + 50 * j,
         "wob_kN": (220.2 + 50 * j) * G0_KN_PER_KGF}
        for j, c in enumerate(["rigid", "medium", "strong"] * (1 if size == "small" else 2))]

    def gen_dri(runs, rng, effects=frozenset()):
        out = []
        for r in runs:
            t = np.arange(50) * 0.1
            df = pd.DataFrame({"time_s": t, "depth_mm": 0.1 * t,
                               "wob_kN": r["wob_kN"] + rng.normal(0, 0.01, t.size)})
            out.append((DrillOffLog(df, {"run": r["run"], "compliance": r["compliance"],
                                         "bit_diameter_mm": 35.0}), dict(r)))
        return out
    dri.generate_drilloff_campaign = gen_dri

    cut = types.ModuleType("labdata.virtuallab.cuttings")
    cut.EFFECTS = {}

    def gen_cut(runs, rng, effects=frozenset()):
        out = []
        for r in runs:
            ap = [2000, 850, 630, 590, 420, 300, 160, 75, 37, 0]
            g = rng.uniform(1, 5, len(ap))
            out.append((SieveResult(pd.DataFrame({"aperture_um": ap, "retained_g": g}),
                                    {"sample": r["run"], "run": r["run"],
                                     "compliance": r["compliance"],
                                     "dry_mass_g": float(g.sum())}), {"run": r["run"]}))
        return out
    cut.generate_sieve_campaign = gen_cut

    ae = types.ModuleType("labdata.virtuallab.ae")
    ae.EFFECTS = {}

    def gen_ae(runs, rng, effects=frozenset()):
        from obspy import Stream, Trace, UTCDateTime
        out = []
        for r in runs:
            st = Stream([Trace(rng.normal(0, 0.01, 64).astype(np.float32),
                               {"network": "AE", "station": f"S{k}", "channel": "HHZ",
                                "sampling_rate": 1e7, "starttime": UTCDateTime(0)})
                         for k in range(1, 5)])
            out.append((AEHits(st, {"run": r["run"], "gain_db": 20.0, "trigger_v": 0.05,
                                    "sensor": "P-wave 1.14 MHz"}), {"n_hits": 1}))
        return out
    ae.generate_ae_campaign = gen_ae
    return {"actuator": act, "drilloff": dri, "cuttings": cut, "ae": ae}


@pytest.fixture
def fake_lab(monkeypatch):
    mods = _fake_modules()
    for name, mod in mods.items():
        monkeypatch.setitem(sys.modules, f"labdata.virtuallab.{name}", mod)
    return mods


def test_effects_catalogue_maps_kinds(fake_lab):
    effects = available_effects()
    assert list(effects) == sorted(["stiffening", "shared", "stick_slip"])
    assert effects["stiffening"].kinds == ("actuator",)
    assert effects["shared"].kinds == ("actuator", "drilloff")
    assert effects["stick_slip"].description == "rpm oscillation"
    assert effects["shared"].description == ("actuator: an effect in two kinds; "
                                             "drilloff: an effect in two kinds")


def test_unknown_effect_lists_the_valid_ones(fake_lab):
    with pytest.raises(InputError, match=r"unknown effect 'nope'; valid effects: shared "
                                         r"\(actuator/drilloff\), stick_slip \(drilloff\), "
                                         r"stiffening \(actuator\)"):
        resolve_effects(["stiffening", "nope"])
    assert resolve_effects(["stiffening", "stiffening"]) == frozenset({"stiffening"})


def test_missing_generator_is_named(monkeypatch, fake_lab, tmp_path):
    monkeypatch.setitem(sys.modules, "labdata.virtuallab.ae", None)
    with pytest.raises(GeneratorMissingError, match=r"labdata\.virtuallab\.ae is missing: "
                                                    r"the ae records cannot be generated"):
        available_effects()
    with pytest.raises(GeneratorMissingError, match=r"labdata\.virtuallab\.ae is missing"):
        generate_campaign(tmp_path / "c", size="small", jobs=1)


@needs_io
def test_missing_writer_is_named(monkeypatch, fake_lab, tmp_path):
    import labdata.io
    monkeypatch.delattr(labdata.io, "write_ae")
    with pytest.raises(GeneratorMissingError, match=r"labdata\.io lacks write_ae: the virtual "
                                                    r"lab writes its files with these writers"):
        generate_campaign(tmp_path / "c", size="small", jobs=1)
    assert not (tmp_path / "c").exists()


@needs_io
def test_orchestration_layout_formats_and_manifest(fake_lab, tmp_path):
    m = generate_campaign(tmp_path / "c", seed=5, size="thesis", jobs=1)
    out = tmp_path / "c"
    formats = {(f["kind"], f["format"]) for f in m["files"]}
    assert formats == {("actuator", "csv"), ("actuator", "tdms"), ("actuator", "lvm"),
                       ("drilloff", "csv"), ("drilloff", "las"), ("sieve", "csv"),
                       ("sieve", "xlsx"), ("ae", "mseed")}
    acts = [f for f in m["files"] if f["kind"] == "actuator"]
    # 12 records: 80 % CSV pattern -> positions 1 and 11 TDMS, 2 LVM.
    assert [f["format"] for f in acts].count("csv") == 9
    assert [f["units"] for f in acts if f["units"]] == [{"force": "N", "displacement": "mm"}]
    assert m["counts"] == {"actuator": 12, "drilloff": 6, "sieve": 6, "ae": 6}
    assert m["seed"] == 5 and m["size"] == "thesis" and m["effects"] == []
    assert m["streams"] == ["actuator", "drilloff", "sieve", "ae"]
    assert {"numpy", "pandas", "obspy", "npTDMS", "openpyxl", "lasio",
            "python"} <= set(m["versions"])
    assert m["bitrock_version"]
    on_disk = json.loads((out / "manifest.json").read_text())
    assert on_disk == m
    for f in m["files"]:
        assert f["path"].startswith(f["kind"] + "/")
        assert hashlib.sha256((out / f["path"]).read_bytes()).hexdigest() == f["sha256"]
        assert f["truth"]  # ground truth carried through
    ae = [f for f in m["files"] if f["kind"] == "ae"]
    assert all((out / f["sidecar"]["path"]).is_file() for f in ae)
    dri_csv = [f for f in m["files"] if f["kind"] == "drilloff" and f["format"] == "csv"]
    assert all(f["units"] == {"wob": "kg", "depth": "mm"} for f in dri_csv)
    assert verify_manifest(out) == []


@needs_io
def test_orchestration_effect_changes_only_its_kind(fake_lab, tmp_path):
    generate_campaign(tmp_path / "a", seed=1, size="small", jobs=1)
    generate_campaign(tmp_path / "b", seed=1, size="small", effects=["stiffening"], jobs=1)
    a, b = _digests(tmp_path / "a"), _digests(tmp_path / "b")
    assert a.keys() == b.keys()
    changed = {k.split("/")[0] for k in a if a[k] != b[k]}
    assert changed == {"actuator", "manifest.json"}


@needs_io
def test_output_folder_policy(fake_lab, tmp_path):
    out = tmp_path / "c"
    generate_campaign(out, seed=0, size="small", jobs=1)
    with pytest.raises(InputError, match=r"output folder is not empty"):
        generate_campaign(out, seed=0, size="small", jobs=1)
    keep = out / "notes.txt"
    keep.write_text("mine")
    generate_campaign(out, seed=2, size="small", overwrite=True, jobs=1)
    assert keep.read_text() == "mine" and read_manifest(out)["seed"] == 2
    other = tmp_path / "other"
    other.mkdir()
    (other / "x.csv").write_text("a")
    with pytest.raises(InputError, match=r"holds no manifest\.json: refusing to overwrite"):
        generate_campaign(other, overwrite=True, jobs=1)
    with pytest.raises(InputError, match=r"size: expected one of thesis, small, got 'huge'"):
        generate_campaign(tmp_path / "d", size="huge", jobs=1)


@needs_io
def test_verify_manifest_detects_changed_and_missing_files(fake_lab, tmp_path):
    out = tmp_path / "c"
    m = generate_campaign(out, seed=0, size="small", jobs=1)
    first, second = m["files"][0]["path"], m["files"][1]["path"]
    with open(out / first, "ab") as fh:
        fh.write(b"\n")
    (out / second).unlink()
    assert sorted(verify_manifest(out)) == sorted([
        (first, "SHA-256 differs from the manifest (file changed)"),
        (second, "listed in the manifest but missing")])


def test_worker_errors_keep_their_class_and_message():
    from labdata.errors import BitrockError, FormatError
    from labdata.virtuallab.campaign import _rebuild_error
    err = _rebuild_error("labdata.errors", "InputError", "size: bad")
    assert type(err) is InputError and str(err) == "size: bad"
    # FormatError needs (path, problem): the message survives in a BitrockError.
    err = _rebuild_error("labdata.errors", "FormatError", "x.csv, line 3: bad")
    assert isinstance(err, BitrockError) and not isinstance(err, FormatError)
    assert str(err) == "x.csv, line 3: bad"


@pytest.mark.parametrize("jobs", [0, -1, 1.5, True])
def test_bad_jobs(fake_lab, tmp_path, jobs):
    with pytest.raises(InputError, match=r"jobs: expected a positive integer, got"):
        generate_campaign(tmp_path / "x", size="small", jobs=jobs)


def test_normalised_xlsx_is_reproducible_and_keeps_cells(tmp_path, monkeypatch):
    openpyxl = pytest.importorskip("openpyxl")
    paths, raw = [], []
    for i, clock in enumerate((1.0e9, 1.5e9)):  # two saves, years apart
        monkeypatch.setattr(time, "time", lambda clock=clock: clock)
        wb = openpyxl.Workbook()
        wb.active.append(["aperture_um", "retained_g"])
        wb.active.append([2000, 0.41])
        p = tmp_path / f"s{i}.xlsx"
        wb.save(p)
        raw.append(p.read_bytes())
        _normalise_xlsx(p)
        paths.append(p)
    monkeypatch.undo()
    assert raw[0] != raw[1]  # openpyxl stamps the time ...
    assert paths[0].read_bytes() == paths[1].read_bytes()  # ... which the normaliser fixes
    ws = openpyxl.load_workbook(paths[0]).active
    assert [[c.value for c in row] for row in ws.iter_rows()] == [["aperture_um", "retained_g"],
                                                                  [2000, 0.41]]
    with zipfile.ZipFile(paths[0]) as z:
        assert b"2000-01-01T00:00:00Z" in z.read("docProps/core.xml")


def test_normalised_lvm_header_times(tmp_path):
    from labdata.virtuallab.campaign import _normalise_lvm
    head = ("LabVIEW Measurement\t\nDate\t{d}\nTime\t{t}\n***End_of_Header***\t\n\t\n"
            "Channels\t2\t\nDate\t{d}\t{d}\t\nTime\t{t}\t{t}\t\n***End_of_Header***\t\n"
            "X_Value\tdisplacement_mm\tforce_kN\tComment\n0.0\t0.5\t15.0\n")
    a, b = tmp_path / "a.lvm", tmp_path / "b.lvm"
    a.write_text(head.format(d="2026/12/13", t="11:00:00.5"))
    b.write_text(head.format(d="2025/01/02", t="09:30:00.25"))
    _normalise_lvm(a)
    _normalise_lvm(b)
    assert a.read_text() == b.read_text() == head.format(d="2000/01/01", t="00:00:00.000000")


# ----------------------------------------------------------------------------- the real lab

def shared_small_campaign(tmp_path_factory):
    """The small seed-0 campaign, generated once per test session (tests/test_cli.py reads
    it too); tests must not modify it."""
    out = tmp_path_factory.getbasetemp() / "vlab-small-seed0"
    if (out / "manifest.json").is_file():
        return out, read_manifest(out)
    return out, generate_campaign(out, seed=0, size="small", overwrite=True)


@pytest.fixture(scope="module")
def small_campaign(tmp_path_factory):
    if _missing(REAL_MODULES):
        pytest.skip(f"missing: {', '.join(_missing(REAL_MODULES))}")
    return shared_small_campaign(tmp_path_factory)


@needs_lab
def test_same_seed_same_bytes_other_seed_other_data(small_campaign, tmp_path):
    out, m = small_campaign
    # jobs=1: in this process, one kind after the other; the fixture used a process pool.
    again = generate_campaign(tmp_path / "again", seed=0, size="small", jobs=1)
    assert _digests(out) == _digests(tmp_path / "again")
    assert again == m
    # Another seed changes every data file. AE is left out of this campaign because
    # writing it dominates the time; its seed dependence is checked on one run below.
    other = generate_campaign(tmp_path / "other", seed=1, size="small",
                              kinds=["actuator", "drilloff", "sieve"])
    a = {f["path"]: f["sha256"] for f in m["files"]}
    b = {f["path"]: f["sha256"] for f in other["files"]}
    assert b.keys() == {k for k in a if not k.startswith("ae/")}
    assert all(a[k] != b[k] for k in b), "every data file must change with the seed"
    from labdata.virtuallab import ae, drilloff
    run = drilloff.plan_lab_runs("small")[:1]
    hits = [ae.generate_ae_campaign(run, spawn_streams(s)["ae"])[0][0].data for s in (0, 1)]
    assert len(hits[0]) != len(hits[1]) or not np.array_equal(hits[0][0].data, hits[1][0].data)


@needs_lab
def test_real_campaign_has_every_kind_and_format(small_campaign):
    out, m = small_campaign
    formats = {(f["kind"], f["format"]) for f in m["files"]}
    assert formats == {("actuator", "csv"), ("actuator", "tdms"), ("actuator", "lvm"),
                       ("drilloff", "csv"), ("drilloff", "las"), ("sieve", "csv"),
                       ("sieve", "xlsx"), ("ae", "mseed")}
    assert verify_manifest(out) == []
    runs = {r["run"] for r in m["runs"]}
    for kind in ("drilloff", "sieve", "ae"):
        assert {f["run"] for f in m["files"] if f["kind"] == kind} == runs


def _close(a, b, rel=1e-9):
    if isinstance(a, (int, float)) and not isinstance(a, bool):
        return b == pytest.approx(a, rel=rel, abs=1e-12)
    return a == b


@needs_lab
def test_round_trip_every_kind_and_format(small_campaign):
    from labdata import io
    from labdata.nomenclature import ACTUATOR_META, DRILLOFF_META, SIEVE_META
    out, m = small_campaign
    canonical = {"actuator": ACTUATOR_META, "drilloff": DRILLOFF_META, "sieve": SIEVE_META,
                 "ae": dict.fromkeys(("gain_db", "trigger_v", "sensor", "run"))}
    runs = {r["run"]: r for r in m["runs"]}
    n_newton = 0
    for f in m["files"]:
        rec = io.load(out / f["path"])
        where = f["path"]
        assert rec.kind == f["kind"], where
        for key in canonical[f["kind"]]:
            if key in f["meta"]:
                assert _close(f["meta"][key], rec.meta.get(key)), (where, key, rec.meta.get(key))
        if f["kind"] == "ae":
            assert len(rec.data) == f["traces"], where
            assert sorted({tr.id for tr in rec.data}) == f["channels"]
            per_station = {st: len(rec.data.select(station=st))
                           for st in f["truth"]["n_records_per_channel"]}
            assert per_station == f["truth"]["n_records_per_channel"], where
            side = json.loads((out / f["sidecar"]["path"]).read_text())
            assert {"gain_db", "trigger_v", "sensor"} <= set(side), where
            for key, value in side.items():
                if key in ("gain_db", "trigger_v", "sensor", "pretrigger_samples"):
                    assert _close(value, rec.meta[key]), (where, key)
            continue
        assert len(rec.data) == f["rows"], where
        if f["kind"] == "actuator":
            truth = f["truth"]
            assert rec.meta["frequency_hz"] == pytest.approx(truth["frequency_hz"], rel=1e-12)
            assert rec.meta["preload_kn"] == pytest.approx(truth["preload_kn"], rel=1e-12)
            assert rec.meta["amplitude_mm"] == pytest.approx(truth["commanded_amplitude_mm"],
                                                             rel=1e-12)
            assert (rec.meta["element"], rec.meta["rings"]) == (truth["element"],
                                                                truth["rings"])
            assert {"time_s", "displacement_mm", "force_kN"} <= set(rec.data.columns)
            if f["units"] == {"force": "N", "displacement": "mm"}:  # the old-DAQ CSV
                raw = pd.read_csv(out / f["path"], comment="#")
                assert "force_N" in raw.columns, where
                np.testing.assert_allclose(rec.data["force_kN"].to_numpy(),
                                           raw["force_N"].to_numpy() * 1e-3, rtol=1e-12)
                n_newton += 1
        if f["kind"] == "drilloff":
            truth = runs[f["run"]]
            assert rec.meta["compliance"] == truth["compliance"], where
            if f["format"] == "csv":
                raw = pd.read_csv(out / f["path"], comment="#")
                assert "wob_kg" in raw.columns and "wob_kN" not in raw.columns, where
                np.testing.assert_allclose(rec.data["wob_kN"].to_numpy(),
                                           raw["wob_kg"].to_numpy() * G0_KN_PER_KGF,
                                           rtol=1e-12, err_msg=where)
            # The logged WOB is the run's suspended mass (sensor noise allowed: 2 %).
            assert np.nanmedian(rec.data["wob_kN"]) == pytest.approx(truth["wob_kN"], rel=0.02)
            # The plan states WOB in kN rounded to 1e-6 kN.
            assert truth["wob_kN"] == pytest.approx(truth["wob_kg"] * G0_KN_PER_KGF, abs=5e-7)
        if f["kind"] == "sieve":
            truth = f["truth"]
            assert rec.meta["dry_mass_g"] == pytest.approx(truth["dry_mass_g"], rel=1e-12)
            assert rec.meta["compliance"] == runs[f["run"]]["compliance"], where
            # Mass balance: retained = dry mass x (1 - loss); 10 masses rounded to 0.01 g.
            assert rec.data["retained_g"].sum() == pytest.approx(
                truth["dry_mass_g"] * (1 - truth["loss_fraction"]), abs=0.1), where
    assert n_newton == 1  # the small campaign holds one old-DAQ actuator CSV (position 5)


@needs_lab
def test_a_kind_alone_gives_the_same_files(small_campaign, tmp_path):
    out, m = small_campaign
    alone = generate_campaign(tmp_path / "sieve", seed=0, size="small", kinds=["sieve"])
    assert alone["kinds"] == ["sieve"] and {f["kind"] for f in alone["files"]} == {"sieve"}
    full = _digests(out)
    part = _digests(tmp_path / "sieve")
    part.pop("manifest.json")
    assert part == {k: full[k] for k in full if k.startswith("sieve/")}


@needs_lab
def test_real_effects_change_only_their_kind(small_campaign, tmp_path):
    out, _ = small_campaign
    base = _digests(out)
    effects = available_effects()
    assert effects, "the generators declare no effects"
    tried = 0
    # AE is left out for time (writing its hits dominates); that an effect reaches only its
    # own kind is the orchestration's job, tested for every kind with the fake lab above.
    for kind in ("actuator", "drilloff", "sieve"):
        name = next((e.name for e in effects.values() if e.kinds == (kind,)), None)
        if name is None:
            continue
        # The effect's kind and one other kind: the other's files must not change.
        kinds = [kind, "sieve" if kind != "sieve" else "drilloff"]
        dest = tmp_path / name
        generate_campaign(dest, seed=0, size="small", effects=[name], kinds=kinds)
        new = _digests(dest)
        assert new.keys() <= base.keys()
        changed = {k.split("/")[0] for k in new if base[k] != new[k]}
        assert changed <= {kind, "manifest.json"}, (name, changed)
        assert kind in changed, f"effect {name} changed no {kind} file"
        tried += 1
    assert tried >= 3


def test_effect_on_a_kind_not_generated(fake_lab, tmp_path):
    with pytest.raises(InputError, match=r"effect 'stiffening' changes actuator records, which "
                                         r"are not generated \(kinds: sieve\)"):
        generate_campaign(tmp_path / "x", effects=["stiffening"], kinds=["sieve"])
    with pytest.raises(InputError, match=r"kinds: expected some of actuator, drilloff, sieve, "
                                         r"ae, got 'rock'"):
        generate_campaign(tmp_path / "x", kinds=["rock"])


@needs_lab
def test_real_unknown_effect(tmp_path):
    valid = available_effects()
    with pytest.raises(InputError, match=r"unknown effect 'no_such_effect'; valid effects: "
                       + ".*".join(sorted(valid))):
        generate_campaign(tmp_path / "x", effects=["no_such_effect"])
    assert not (tmp_path / "x").exists()  # nothing written before the check


@pytest.mark.slow
@needs_lab
def test_thesis_campaign(tmp_path):
    m = generate_campaign(tmp_path / "thesis", seed=0, size="thesis")
    runs = m["runs"]
    assert len(runs) == 15  # 3 compliance settings x 5 WOB steps
    assert sorted({r["compliance"] for r in runs}) == ["medium", "rigid", "strong"]
    assert sorted({r["wob_kg"] for r in runs}) == pytest.approx(
        list(np.linspace(220.20, 515.65, 5)), abs=0.006)
    assert m["counts"]["drilloff"] == m["counts"]["sieve"] == m["counts"]["ae"] == 15
    acts = [f["meta"] for f in m["files"] if f["kind"] == "actuator"]
    assert {a["element"] for a in acts} == {"spring", "rubber"}
    freqs = {a["frequency_hz"] for a in acts}
    assert min(freqs) == 4.5 and max(freqs) == 19
    assert verify_manifest(tmp_path / "thesis") == []
