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
