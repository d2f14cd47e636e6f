"""All-or-nothing output folders (output/outdir.py)."""

from __future__ import annotations

import pytest

from gafd_cad.errors import OutputError
from gafd_cad.output.outdir import OutputFolder, inside


def test_a_failed_write_leaves_nothing(tmp_path):
    target = tmp_path / "out"
    with pytest.raises(RuntimeError):
        with OutputFolder(target) as tmp:
            (tmp / "report.json").write_text("{}")
            raise RuntimeError("the run failed half-way")
    assert not target.exists() and list(tmp_path.iterdir()) == []


def test_a_complete_write_is_moved_into_place(tmp_path):
    target = tmp_path / "out"
    with OutputFolder(target) as tmp:
        (tmp / "report.json").write_text("1")
        assert not target.exists()  # nothing visible until it is complete
    assert (target / "report.json").read_text() == "1" and [p.name for p in tmp_path.iterdir()] == ["out"]


def test_an_earlier_result_needs_force_and_is_replaced_whole(tmp_path):
    target = tmp_path / "out"
    with OutputFolder(target) as tmp:
        (tmp / "report.json").write_text("old")
        (tmp / "extra.txt").write_text("old")
    with pytest.raises(OutputError, match="--force"):
        OutputFolder(target).check()
    with OutputFolder(target, force=True) as tmp:
        (tmp / "report.json").write_text("new")
    assert (target / "report.json").read_text() == "new" and not (target / "extra.txt").exists()


def test_a_folder_of_other_files_is_never_replaced(tmp_path):
    target = tmp_path / "mine"
    target.mkdir()
    (target / "thesis.tex").write_text("precious")
    with pytest.raises(OutputError, match="holds no gafd-cad result"):
        OutputFolder(target, force=True).check()
    assert (target / "thesis.tex").read_text() == "precious"


def test_names_cannot_leave_the_folder(tmp_path):
    assert inside(tmp_path, "report.json") == (tmp_path / "report.json").resolve()
    for bad in ("../escape.txt", "/etc/passwd", "sub/../../x"):
        with pytest.raises(OutputError):
            inside(tmp_path, bad)
