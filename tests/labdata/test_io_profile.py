"""Format profiles (labdata.io.profile): column maps, file-name patterns, metadata sources,
discovery, and every mistake a profile can make (each error names the profile file, the
entry and the problem). Files are written by the tests; values are checked against the
numbers written."""
from __future__ import annotations

import re

import numpy as np
import pytest

from labdata.errors import FormatError
from labdata.io import load, read_actuator, read_drilloff
from labdata.io.profile import (PROFILE_NAME, NamePattern, entry_for, load_profile,
                                parse_profile, use_profile)

FS = 500.0  # sample rate of the synthetic files [Hz]


def _headerless(path, n=1000, sep="  ", f_hz=4.0, amp_mm=2.0, newline="\n"):
    """t [s], x [mm], v [mm/s], F [N] without a header; returns the values written, as
    numpy's own text parser reads them back (the independent reference)."""
    t = np.arange(n) / FS
    x = amp_mm * np.sin(2 * np.pi * f_hz * t)
    v = amp_mm * 2 * np.pi * f_hz * np.cos(2 * np.pi * f_hz * t)
    F = 1500.0 + 800.0 * np.sin(2 * np.pi * f_hz * t + 0.3)
    arr = np.column_stack([t, x, v, F])
    path.write_bytes((newline.join(sep.join(f"{c:.9e}" for c in row) for row in arr)
                      + newline).encode())
    return np.loadtxt(path)


UTFSM_LIKE = """\
version = 1
[[files]]
name = "rig"
glob = "*mm*Hz*A.txt"
kind = "actuator"
header = false
delimiter = "whitespace"
name_pattern = "{amplitude_mm:x}mm{frequency_hz:x}Hz{current_A:x}A.txt"
[files.columns]
0 = "time_s"
1 = "displacement_mm"
2 = "velocity_mm_s"
3 = "force_N"
[files.meta]
element = "MR damper"
"""


def _case(tmp_path, name="2mm5Hz0A.txt", profile=UTFSM_LIKE, **kw):
    """A headerless file ``name`` and a profile file: ``(file, values written, profile)``."""
    f = tmp_path / name
    arr = _headerless(f, **kw)
    prof = tmp_path / "p.toml"
    prof.write_text(profile)
    return f, arr, prof


def test_headerless_file_through_a_profile_values_units_and_name_metadata(tmp_path):
    f, arr, prof = _case(tmp_path, "2mm4Hz0x25A.txt")
    rec = read_actuator(f, profile=prof)
    assert rec.kind == "actuator"
    assert list(rec.data.columns) == ["time_s", "displacement_mm", "force_kN", "velocity_mm_s"]
    np.testing.assert_allclose(rec.data["time_s"], arr[:, 0], rtol=1e-15)
    np.testing.assert_allclose(rec.data["force_kN"], arr[:, 3] / 1000.0, rtol=1e-15)  # N -> kN
    np.testing.assert_allclose(rec.data["velocity_mm_s"], arr[:, 2], rtol=1e-15)
    # "0x25" read as 0.25 because the pattern says {current_A:x}
    assert rec.meta["amplitude_mm"] == 2.0 and rec.meta["frequency_hz"] == 4.0
    assert rec.meta["current_a"] == 0.25 and isinstance(rec.meta["current_a"], float)
    assert rec.meta["element"] == "MR damper"
    # derived from the time column, 1 / (1/500 s)
    assert rec.meta["sample_rate_hz"] == pytest.approx(FS, rel=1e-9)
    assert rec.provenance["derived"] == {"sample_rate_hz": "1 / median step of time_s"}
    assert rec.provenance["meta_sources"]["current_a"] == "file name"
    assert rec.provenance["name_fields"] == {"amplitude_mm": 2.0, "frequency_hz": 4.0,
                                             "current_A": 0.25}
    assert rec.provenance["original_units"]["force_N"] == "N"
    assert rec.provenance["profile"]["entry"] == "files[1] ('rig')"
    # frequency and amplitude are given; the preload is not: a QC note, not a refusal
    notes = [q for q in rec.qc if q.code == "metadata_missing"]
    assert len(notes) == 1 and notes[0].severity == "info" and "preload_kn" in notes[0].message
    assert "frequency_hz" not in notes[0].message


@pytest.mark.parametrize("newline, sep", [("\r\n", "\t"), ("\n", " "), ("\r\n", "   ")])
def test_profile_reads_crlf_tabs_and_blank_runs(tmp_path, newline, sep):
    f = tmp_path / "10mm1Hz1A.txt"
    arr = _headerless(f, sep=sep, newline=newline)
    prof = tmp_path / "p.toml"
    prof.write_text(UTFSM_LIKE.replace('delimiter = "whitespace"\n', ""))  # sniffed
    rec = read_actuator(f, profile=prof)
    assert len(rec.data) == len(arr)
    np.testing.assert_allclose(rec.data["displacement_mm"], arr[:, 1], rtol=1e-15)
    assert rec.meta["current_a"] == 1.0


def test_profile_found_in_the_folder_and_above(tmp_path):
    sub = tmp_path / "actuator" / "day1"
    sub.mkdir(parents=True)
    f = sub / "5mm3Hz0x5A.txt"
    _headerless(f)
    (tmp_path / PROFILE_NAME).write_text(UTFSM_LIKE)
    rec = load(f)  # no profile= : found two folders up
    assert rec.meta["current_a"] == 0.5 and rec.meta["frequency_hz"] == 3.0
    # a closer profile wins
    (sub / PROFILE_NAME).write_text(UTFSM_LIKE.replace('"MR damper"', '"other"'))
    assert load(f).meta["element"] == "other"
    # profile=False reads without one: a headerless file is then refused, with the hint
    with pytest.raises(FormatError, match=r"headerless file; say what its columns hold in a "
                                          r"format profile"):
        load(f, profile=False)


def test_use_profile_is_what_format_option_sets(tmp_path):
    f = tmp_path / "2mm5Hz0A.txt"
    _headerless(f)
    prof = tmp_path / "elsewhere.toml"
    prof.write_text(UTFSM_LIKE)
    with use_profile(prof):
        assert load(f).meta["amplitude_mm"] == 2.0
    with pytest.raises(FormatError, match="headerless"):
        load(f)


def test_files_no_entry_matches_are_read_as_without_profile(tmp_path):
    prof = tmp_path / PROFILE_NAME
    prof.write_text(UTFSM_LIKE)
    f = tmp_path / "plain.csv"
    f.write_text("# sample_rate_hz: 100\ntime_s,displacement_mm,force_kN\n"
                 + "".join(f"{i / 100},{np.sin(i / 5):.6f},{np.cos(i / 5):.6f}\n"
                           for i in range(300)))
    assert entry_for(f) is None
    rec = load(f)
    assert rec.kind == "actuator" and "profile" not in rec.provenance


def test_header_names_mapped_and_unmapped_columns_kept(tmp_path):
    f = tmp_path / "foreign.csv"
    n = 400
    t = np.arange(n) / 100.0
    rows = "".join(f"{a:.4f};{2 * np.sin(a):.5f};{30 * np.cos(a):.5f};{20 + a:.3f}\n"
                   .replace(".", ",") for a in t)
    f.write_text("# operator: AB\nZeit;Weg;Kraft;Temp\n" + rows, encoding="utf-8")
    prof = tmp_path / "p.toml"
    prof.write_text('[[files]]\nkind = "actuator"\n[files.columns]\nZeit = "time_s"\n'
                    'Weg = "displacement_in"\n2 = "force_lbf"\n')
    rec = read_actuator(f, profile=prof)
    assert rec.provenance["decimal"] == "," and rec.provenance["delimiter"] == ";"
    np.testing.assert_allclose(rec.data["displacement_mm"],
                               np.round(2 * np.sin(t), 5) * 25.4, rtol=1e-12)
    np.testing.assert_allclose(rec.data["force_kN"],
                               np.round(30 * np.cos(t), 5) * 4.4482216152605e-3, rtol=1e-12)
    assert "Temp" in rec.data  # not in the map: kept as read
    np.testing.assert_allclose(rec.data["Temp"], np.round(20 + t, 3), rtol=1e-12)
    assert rec.meta["operator"] == "AB"


def test_metadata_sources_must_agree(tmp_path):
    f = tmp_path / "2mm5Hz0A.txt"
    arr = _headerless(f)
    text = f.read_text()
    f.write_text("# frequency_hz: 5\n" + text)  # agrees with the name: fine
    prof = tmp_path / "p.toml"
    prof.write_text(UTFSM_LIKE)
    assert read_actuator(f, profile=prof).meta["frequency_hz"] == 5.0
    f.write_text("# frequency_hz: 7\n" + text)
    with pytest.raises(FormatError, match=r"2mm5Hz0A\.txt: format profile \S*p\.toml, "
                                          r"files\[1\] \('rig'\): metadata 'frequency_hz' is "
                                          r"5\.0 from the file name but 7\.0 from the file"):
        read_actuator(f, profile=prof)
    assert len(arr) == 1000


def test_name_pattern_types():
    p = NamePattern.compile("{amplitude_mm:x}mm{frequency_hz:x}Hz{current_A:x}A.txt")
    assert p.values("25mm0x1Hz0x75A.txt") == {"amplitude_mm": 25.0, "frequency_hz": 0.1,
                                              "current_A": 0.75}
    assert p.values("25mm0.1Hz1A.txt") is None  # the pattern says the decimal mark is x
    q = NamePattern.compile("run{run:int}_{rock:text}_*_{wob_kg}.csv")
    assert q.values("run07_granite_day2_294.32.csv") == {"run": 7, "rock": "granite",
                                                         "wob_kg": 294.32}
    assert q.values("run07_granite.csv") is None


def test_pattern_that_does_not_match_a_file_names_profile_entry_and_file(tmp_path):
    f, arr, prof = _case(tmp_path, "10mmXHz1A.txt")
    with pytest.raises(FormatError) as exc:
        read_actuator(f, profile=prof)
    msg = str(exc.value)
    assert msg.startswith(str(f)) and str(prof) in msg and "files[1] ('rig')" in msg
    assert "name_pattern '{amplitude_mm:x}mm{frequency_hz:x}Hz{current_A:x}A.txt' does not " \
           "match the file name '10mmXHz1A.txt'" in msg


@pytest.mark.parametrize("name, profile, reader, pattern", [
    ("2mm5Hz0A.txt", UTFSM_LIKE.replace('3 = "force_N"', '4 = "force_N"'), read_actuator,
     r"files\[1\] \('rig'\): columns\.4 = 'force_N': column index 4 out of range: the file "
     r"has 4 column\(s\) \(0-3\)"),
    ("a.csv", '[[files]]\nkind = "actuator"\n[files.columns]\nZeit = "time_s"\n'
              'Weg = "displacement_mm"\nForce = "force_N"\n', read_actuator,
     r"columns\.'Force': no such column in the header \(columns: Zeit, Weg, Kraft\)"),
    ("2mm5Hz0A.txt", UTFSM_LIKE, read_drilloff,
     r"files\[1\] \('rig'\): kind = 'actuator', but a drilloff record"),
    ("2mm5Hz0A.txt", UTFSM_LIKE.replace("0 = ", "x = "), read_actuator,
     r"columns\.'x': the file has no header row to find the name in; map its 4 column\(s\) "
     r"by index \(0-3\)"),
])
def test_errors_found_when_a_file_is_read(tmp_path, name, profile, reader, pattern):
    f, arr, prof = _case(tmp_path, name, profile=profile)
    if name == "a.csv":
        f.write_text("Zeit,Weg,Kraft\n0,1,2\n0.01,1,2\n0.02,1,2\n")
    with pytest.raises(FormatError, match=pattern) as exc:
        reader(f, profile=prof)
    assert re.match(rf"{re.escape(str(f))}(, line \d+)?: format profile {re.escape(str(prof))}"
                    rf", files\[1\]", str(exc.value)), str(exc.value)


@pytest.mark.parametrize("text, pattern", [
    (UTFSM_LIKE.replace('"force_N"', '"forse_N"'),
     r"files\[1\] \('rig'\): columns\.3 = 'forse_N': unknown quantity"),
    (UTFSM_LIKE.replace('"force_N"', '"force_lbs"'),
     r"files\[1\] \('rig'\): columns\.3 = 'force_lbs'.*unknown unit 'lbs'"),
    (UTFSM_LIKE.replace('"force_N"', '"force_mm"'),
     r"columns\.3 = 'force_mm'.*"),
    (UTFSM_LIKE.replace('header = false', 'headr = false'),
     r"files\[1\] \('rig'\): unknown key\(s\) 'headr' \(allowed: name, "),
    (UTFSM_LIKE.replace('kind = "actuator"', 'kind = "damper"'),
     r"kind must be one of .actuator., .drilloff., .sieve., got .damper."),
    (UTFSM_LIKE.replace('delimiter = "whitespace"', 'delimiter = "|"'),
     r"delimiter must be one of"),
    (UTFSM_LIKE.replace('header = false', 'header = "no"'),
     r"header must be true or false, got 'no'"),
    (UTFSM_LIKE.replace("{current_A:x}A", "{current_A:xy}A"),
     r"name_pattern .*: field \{current_A:xy\}: the type must be num, int, text"),
    (UTFSM_LIKE.replace("{current_A:x}A", "{current_A:x}A}"), r"unbalanced"),
    (UTFSM_LIKE.replace('2 = "velocity_mm_s"', '2 = "displacement_in"'),
     r"columns\.1 and columns\.2 both give 'displacement_mm'"),
    (UTFSM_LIKE.replace('element = "MR damper"', 'preload_kn = "heavy"'),
     r"files\[1\] \('rig'\): meta: metadata 'preload_kn' must be a number"),
    (UTFSM_LIKE.replace("{amplitude_mm:x}mm", "{amplitude_mm:text}mm"),
     r"name_pattern: metadata 'amplitude_mm' must be a number"),
    ("version = 1\n", r"no \[\[files\]\] entries"),
    ("version = 2\n[[files]]\n", r"version must be 1"),
    ('kind = "actuator"\n[[files]]\n', r"unknown top-level key\(s\) 'kind'.*under \[\[files\]\]"),
    ("[[files]\nkind=1", r"not valid TOML"),
    ('[[files]]\nformat = "mat"\n[files.columns]\n0 = "time_s"\n',
     r"columns\.0: a MATLAB column is a variable expression"),
    ('[[files]]\nformat = "mat"\n[files.columns]\n"x_F[:,a]" = "time_s"\n',
     r"index 'a' is not an integer"),
])
def test_profile_errors_name_the_file_the_entry_and_the_problem(tmp_path, text, pattern):
    prof = tmp_path / "bad.toml"
    prof.write_text(text)
    with pytest.raises(FormatError) as exc:
        load_profile(prof)
    msg = str(exc.value)
    assert msg.startswith(f"{prof}: format profile: "), msg
    assert re.search(pattern, msg), msg


def test_defaults_are_merged_into_each_entry():
    prof = parse_profile(b'[defaults]\nkind = "actuator"\n[defaults.columns]\nA = "time_s"\n'
                         b'[defaults.meta]\nelement = "x"\n'
                         b'[[files]]\nglob = "a*"\nmeta = { rings = 3 }\n'
                         b'[[files]]\nglob = "b*"\n[files.columns]\nB = "force_N"\n', "p.toml")
    a, b = prof.entries
    assert a.kind == b.kind == "actuator"
    assert a.meta == {"element": "x", "rings": 3} and b.meta == {"element": "x"}
    assert [c.source for c in b.columns] == ["A", "B"]
    assert prof.entry_for("dir/b1.csv") is b and prof.entry_for("c.csv") is None


def test_extra_column_outside_the_nomenclature(tmp_path):
    f = tmp_path / "2mm5Hz0A.txt"
    arr = _headerless(f)
    prof = tmp_path / "p.toml"
    prof.write_text(UTFSM_LIKE.replace('2 = "velocity_mm_s"',
                                       '2 = { column = "coil_signal_V", extra = true }'))
    rec = read_actuator(f, profile=prof)
    np.testing.assert_allclose(rec.data["coil_signal_V"], arr[:, 2], rtol=1e-15)


def test_a_globless_entry_leaves_self_describing_formats_alone(tmp_path):
    import shutil
    from pathlib import Path
    data = Path(__file__).resolve().parents[1] / "data"
    shutil.copy(data / "labview_comma_2seg.lvm", tmp_path / "rig.lvm")
    shutil.copy(data / "drilloff_time.las", tmp_path / "log.las")
    f, arr, _ = _case(tmp_path, "2mm5Hz0A.txt")
    (tmp_path / PROFILE_NAME).write_text(UTFSM_LIKE.replace('glob = "*mm*Hz*A.txt"\n', ""))
    assert load(tmp_path / "rig.lvm").provenance["format"] == "lvm"
    assert load(tmp_path / "log.las").kind == "drilloff"
    assert load(f).meta["current_a"] == 0.0


def test_header_true_accepts_channel_numbers_and_skips_preamble_and_units_row(tmp_path):
    f = tmp_path / "daq.txt"
    rows = "".join(f"{i / 100:.2f}\t{np.sin(i / 10):.4f}\t{np.cos(i / 10):.4f}\n"
                   for i in range(200))
    f.write_text("DAQ export v2\nstation 4\n1\t2\t3\ns\tmm\tkN\n" + rows)
    prof = tmp_path / "p.toml"
    prof.write_text('[[files]]\nkind = "actuator"\nheader = true\nskip_rows = 2\n'
                    'skip_after_header = 1\n[files.columns]\n0 = "time_s"\n'
                    '1 = "displacement_mm"\n2 = "force_kN"\n')  # digits: always indices
    ref = np.loadtxt(f, skiprows=4)
    rec = read_actuator(f, profile=prof)
    np.testing.assert_array_equal(rec.data[["time_s", "displacement_mm", "force_kN"]]
                                  .to_numpy(), ref)
    assert rec.provenance["skipped_lines"] == 2


def test_a_file_the_profile_does_not_map_says_so_when_it_fails(tmp_path):
    f, arr, prof = _case(tmp_path, "run_a.txt")  # the glob *mm*Hz*A.txt misses it
    with pytest.raises(FormatError, match=r"run_a\.txt, line 1: the first row after the "
                                          r"metadata holds numbers.*\[the format profile "
                                          r"\S*p\.toml has no entry for 'run_a\.txt'; its "
                                          r"globs: files\[1\] \('rig'\): \*mm\*Hz\*A\.txt\]"):
        read_actuator(f, profile=prof)
    with use_profile(prof), pytest.raises(FormatError, match=r"has no entry for 'run_a\.txt'"):
        load(f)
