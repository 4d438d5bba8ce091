"""Shared fixtures: the ROM's calibration table (three effect-free virtual campaigns).

Seeds: the calibration campaigns use `reports.validation.study.CALIBRATION_SEEDS`
(910001-910003). The detection tests draw campaign seeds from 30000-30999, a
range never used while the loop was developed (development used seeds < 1000);
the bench study uses 20000-20049.
"""
import pytest

from reports.validation.study import calibration_table


@pytest.fixture(scope="session")
def calibration():
    return calibration_table()
