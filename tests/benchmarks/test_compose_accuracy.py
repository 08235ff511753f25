"""benchmarks/compose_accuracy.py: the shipped models' rows from several runs in one file, each run with the file it
came from, and a row measured twice refused."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchmarks.compose_accuracy import compose, markdown


def _file(path: Path, rows: dict[str, dict], dataset: str) -> Path:
    run = {"dataset": dataset, "argv": ["--dataset", dataset], "rows": sorted(rows)}
    path.write_text(json.dumps({"rows": rows, "runs": [run]}))
    return path


def _row(n: int, top1: float) -> dict[str, object]:
    return {"cases": 10, "rates": {f"s{n}_top1": top1, f"s{n}_top10": 1.0}, "neighbor": None, "median_s": 0.1}


def test_rows_of_every_file_with_the_build_each_came_from(tmp_path: Path) -> None:
    two = _file(tmp_path / "a.json", {"2|test|T panda-hand": _row(2, 0.8), "2|test|B panda-hand": _row(2, 0.5)},
                "data/dataset/cpu-final")
    five = _file(tmp_path / "b.json", {"5|test|U inspire-hand": _row(5, 0.0)}, "data/dataset/cpu-many-heldout")
    result = compose([two, five])
    assert set(result["rows"]) == {"2|test|T panda-hand", "2|test|B panda-hand", "5|test|U inspire-hand"}
    assert result["rows"]["2|test|T panda-hand"]["rates"]["s2_top1"] == 0.8
    assert [(r["file"], r["dataset"]) for r in result["runs"]] == [
        (str(two), "data/dataset/cpu-final"), (str(five), "data/dataset/cpu-many-heldout")]
    text = markdown(result)
    assert "**2 fingers**" in text and "**5 fingers**" in text and "| T panda-hand | test | 10 |" in text
    assert f"{five}: `data/dataset/cpu-many-heldout`" in text


def test_a_row_in_two_files_is_refused(tmp_path: Path) -> None:
    a = _file(tmp_path / "a.json", {"2|test|T panda-hand": _row(2, 0.8)}, "data/dataset/cpu-final")
    b = _file(tmp_path / "b.json", {"2|test|T panda-hand": _row(2, 0.7)}, "data/dataset/cpu-2f-test")
    with pytest.raises(ValueError, match="T panda-hand"):
        compose([a, b])
