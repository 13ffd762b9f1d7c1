"""Packaging of sst_stiffness: valid ament_python source layout, and installed layout under colcon."""

from pathlib import Path

import pytest
from sst_msgs_py.testing.ament_layout import check_installed_layout, check_source_layout, installed_prefix

PACKAGE_DIR = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.packaging


def test_source_layout():
    assert check_source_layout(PACKAGE_DIR) == []


def test_installed_layout():
    prefix = installed_prefix(PACKAGE_DIR.name)
    if prefix is None:
        pytest.skip("no ament prefix holds this package (run under colcon test)")
    assert check_installed_layout(PACKAGE_DIR, prefix) == []
