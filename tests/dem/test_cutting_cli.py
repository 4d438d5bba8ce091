"""``bitrock dem cut`` / ``sweep`` through the real command line: the error paths."""
from reports.cli import main


def test_missing_config_is_one_line_and_exit_2(tmp_path, capsys):
    rc = main(["dem", "cut", "--config", str(tmp_path / "nope.toml")])
    err = capsys.readouterr().err
    assert rc == 2
    assert "nope.toml: config file not found" in err and "Traceback" not in err


def test_unknown_key_names_file_and_key(tmp_path, capsys):
    cfg = tmp_path / "run.toml"
    cfg.write_text("[run]\ndepth_mm = 1.0\nsped_m_s = 1.0\n")
    rc = main(["dem", "cut", "--config", str(cfg)])
    err = capsys.readouterr().err
    assert rc == 2
    assert "run.toml: [run] unknown key 'sped_m_s'" in err and "Traceback" not in err


def test_sweep_damper_json_errors_are_one_line(tmp_path, capsys):
    cfg = tmp_path / "sweep.toml"
    cfg.write_text("[sweep]\ntools = ['soft']\n[tools.soft]\nkind = 'pvard'\n"
                   "damper_json = 'missing.json'\n")
    rc = main(["dem", "sweep", "--config", str(cfg), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    assert "[tool] damper_json='missing.json'" in err and "not found" in err
    (tmp_path / "k.json").write_text('{"records": [{"element": "spring", "rings": 2, '
                                     '"harmonic_stiffness_kN_mm": 1.0}]}')
    cfg.write_text(cfg.read_text().replace("missing.json", "k.json"))
    rc = main(["dem", "sweep", "--config", str(cfg), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and "k.json: no analysed 'rubber' records" in err
    rc = main(["dem", "sweep", "--config", str(cfg), "--workers", "0"])
    assert rc == 2 and "--workers 0: must be >= 1" in capsys.readouterr().err
