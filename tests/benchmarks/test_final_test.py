"""benchmarks/final_test.py: which row is the served one, the difference to the baseline, and the refusal of rows
measured on other cases."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchmarks.final_test import collect, markdown


def _rates(n: int, top1: float, top10: float) -> dict[str, float]:
    return {f"s{n}_top1": top1, f"s{n}_top10": top10}


def _file(path: Path, rows: dict[str, dict], dataset: str = "data/dataset/cpu-final") -> Path:
    path.write_text(json.dumps({"rows": rows, "runs": [{"dataset": dataset}]}))
    return path


def test_served_order_is_the_shape_row_for_3_fingers_and_the_network_for_2(tmp_path: Path) -> None:
    two = _file(tmp_path / "a.json", {
        "2|test|T panda-hand": {"cases": 40, "rates": _rates(2, 0.75, 0.9)},
        "2|test|B panda-hand": {"cases": 40, "rates": _rates(2, 0.5, 1.0)},
        "2|train|T panda-hand": {"cases": 30, "rates": _rates(2, 0.1, 0.2)},  # not a test row: left out
    })
    three = _file(tmp_path / "b.json", {
        "3|test|U shadow-3f": {"cases": 100, "rates": _rates(3, 0.6, 0.8)},
        "3|test|U+shape shadow-3f": {"cases": 100, "rates": _rates(3, 0.7, 0.85)},
        "3|test|B shadow-3f": {"cases": 100, "rates": _rates(3, 0.3, 0.9)},
        "3|test|B+shape shadow-3f": {"cases": 100, "rates": _rates(3, 0.4, 0.9)},
        "3|test|B+net shadow-3f": {"cases": 100, "rates": _rates(3, 0.45, 0.9)},
        "3|test|B+net+shape shadow-3f": {"cases": 100, "rates": _rates(3, 0.55, 0.95)},
        "3|test|swap a/b": {"cases": 100, "rates": _rates(3, 0.0, 0.0)},
    })
    chosen = _file(tmp_path / "c.json", {"3|test|U+shape shadow-3f": {"cases": 108, "rates": _rates(3, 0.8, 0.9)}},
                   dataset="data/dataset/cpu-3f-test")
    result = collect([two, three], [chosen])
    hands = {e["hand"]: e for e in result["hands"]}  # type: ignore[union-attr]
    assert list(hands) == ["panda-hand", "shadow-3f"]
    assert not hands["panda-hand"]["served_is_shape"] and hands["shadow-3f"]["served_is_shape"]
    assert hands["panda-hand"]["served_minus_baseline"] == pytest.approx(0.25)
    assert hands["shadow-3f"]["served_minus_baseline"] == pytest.approx(0.4)  # 0.7 served against B's 0.3
    assert hands["shadow-3f"]["chosen_on"]["top1"] == pytest.approx(0.8)
    assert "chosen_on" not in hands["panda-hand"]
    # the baseline in the network's order: for 3 fingers the one the service verifies, then in shape order
    assert hands["shadow-3f"]["baseline_network_order"]["top1"] == pytest.approx(0.55)
    assert hands["panda-hand"]["baseline_network_order"] is None
    table = markdown(result)
    assert "| 55.0 [" in table and "/ 95.0 | +40.0 |" in table
    assert "| U shadow-3f | 100 | 60.0 [" in table and "| +40.0 | 80.0 (108) |" in table
    assert "| T panda-hand | 40 | 75.0 [" in table and "as network" in table


def test_rows_on_other_cases_are_refused(tmp_path: Path) -> None:
    bad = _file(tmp_path / "a.json", {
        "3|test|T jaco-3f": {"cases": 100, "rates": _rates(3, 0.1, 0.2)},
        "3|test|B jaco-3f": {"cases": 99, "rates": _rates(3, 0.1, 0.2)},
    })
    with pytest.raises(ValueError, match="different cases"):
        collect([bad], [])
