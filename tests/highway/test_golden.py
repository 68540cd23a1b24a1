"""The golden files (tests/highway/golden.py) against live stock highway-env, and the files themselves."""

from __future__ import annotations

import pytest

from tests.highway import golden

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning", "ignore::UserWarning")


def test_every_record_has_its_file_and_the_folder_stays_small():
    files = {path.stem: path.stat().st_size for path in golden.DATA.glob("*.npz")}
    assert set(files) == set(golden.RECORDS)
    assert sum(files.values()) < 3 * 2**20


def test_a_file_reads_back_as_it_was_recorded(tmp_path, monkeypatch):
    data = golden.load("resets-corridor-drop")
    monkeypatch.setattr(golden, "DATA", tmp_path)
    golden.save("resets-corridor-drop", data)
    again = golden.load("resets-corridor-drop")
    assert golden.same(again, data) and isinstance(again["states"][0]["lane"][0], tuple)
    data["states"][1]["speed"][3] += 1e-12
    assert not golden.same(again, data)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(golden.RECORDS))
def test_golden_files_equal_live_highway_env(name):
    """Regenerate with ``python -m tests.highway.golden NAME`` when this fails for a reason."""
    assert golden.same(golden.record(name), golden.load(name)), name
