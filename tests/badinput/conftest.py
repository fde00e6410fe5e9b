"""Fixtures shared by the bad-input tests: one finished run per module, a fresh copy per test."""

import pytest
from badinput_helpers import copy_run, finished_run


@pytest.fixture(scope="module")
def source_run(tmp_path_factory):
    return finished_run(tmp_path_factory.mktemp("source") / "run")


@pytest.fixture
def run_dir(source_run, tmp_path):
    return copy_run(source_run, tmp_path / "run")
