"""reports.config: defaults, overrides, and a clear error for every bad key or value."""
import pytest

from reports.config import DEFAULTS, SECTION_KEYS, ConfigError, load_config, make_config


def _write(tmp_path, text):
    p = tmp_path / "report.toml"
    p.write_text(text, encoding="utf-8")
    return p


def test_defaults_and_overrides(tmp_path):
    assert load_config(None) == make_config() == DEFAULTS
    p = _write(tmp_path, '[report]\ntitle = "Lab 2026"\nsections = ["inventory", "dem"]\n'
                         '[drilloff]\nconfidence = 0.9\nrated_rpm = 300\n'
                         '[dem]\npredictions = "dem/rop.csv"\n')
    cfg = load_config(p)
    assert cfg["report"]["title"] == "Lab 2026"
    assert cfg["report"]["sections"] == ["inventory", "dem"]
    assert cfg["drilloff"]["confidence"] == 0.9
    assert cfg["drilloff"]["rated_rpm"] == 300.0 and isinstance(cfg["drilloff"]["rated_rpm"],
                                                                  float)
    assert cfg["dem"]["predictions"] == str((tmp_path / "dem" / "rop.csv").resolve())
    assert cfg["cuttings"] == DEFAULTS["cuttings"]  # untouched tables keep their defaults
    assert DEFAULTS["report"]["sections"] == list(SECTION_KEYS)  # defaults not mutated


@pytest.mark.parametrize("text, match", [
    ("[reprot]\ntitle = 'x'\n", r"report\.toml: unknown table \[reprot\] \(known: report"),
    ("[report]\ntitel = 'x'\n", r"unknown key 'titel' in \[report\] \(known: title"),
    ("[report]\ndpi = '100'\n", r"\[report\] dpi must be an integer, got '100'"),
    ("[acoustic]\nenabled = 1\n", r"\[acoustic\] enabled must be true or false, got 1"),
    ("[drilloff]\nconfidence = 1.5\n", r"\[drilloff\] confidence must be in \[0.5, 1\)"),
    ("[drilloff]\ntorque_location = 'top'\n", r"torque_location must be 'bit', 'surface'"),
    ("[report]\nsections = ['inventory', 'dmper']\n", r"unknown section\(s\) 'dmper'"),
    ("[report]\nfigure_formats = ['svg']\n", r"must include 'png'"),
    ("[report]\nfigure_formats = ['jpg', 'png']\n", r"figure_formats must be some of png"),
    ("[report]\nfloat_format = '%d %d'\n", r"float_format '%d %d' is not a printf format"),
    ("[report]\nmax_table_rows = 0\n", r"max_table_rows must be >= 1, got 0"),
    ("report = 3\n", r"\[report\] must be a table of keys, got int"),
    ("[report\ntitle = 'x'\n", r"report\.toml: not valid TOML: .*line 1"),
])
def test_bad_config_is_a_clear_error(tmp_path, text, match):
    with pytest.raises(ConfigError, match=match):
        load_config(_write(tmp_path, text))


def test_missing_config_file(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_config(tmp_path / "none.toml")


def test_every_key_is_documented():
    import reports.config as rc
    doc = rc.__doc__
    for table, keys in DEFAULTS.items():
        assert f"[{table}]" in doc, table
        for key in keys:
            assert f"    {key} = " in doc, (table, key)
