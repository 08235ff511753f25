"""benchmarks/candidates.py: its intervals against scipy's, and its refusal of runs on other cases."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchmarks.candidates import compare, markdown, wilson


@pytest.mark.parametrize(("k", "n"), [(0, 30), (15, 30), (61, 111), (111, 111), (1, 106)])
def test_wilson_matches_scipy(k: int, n: int) -> None:
    stats = pytest.importorskip("scipy.stats")
    ref = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    lo, hi = wilson(k / n, n)
    assert lo == pytest.approx(ref.low, abs=1e-6) and hi == pytest.approx(ref.high, abs=1e-6)


def _run(path: Path, cases: int, top1: float) -> Path:
    rows = {"3|test|T allegro-3f": {"cases": cases, "rates": {"s3_top1": top1, "s3_top10": 0.9}},
            "3|test|U shadow-3f": {"cases": 108, "rates": {"s3_top1": 0.5, "s3_top10": 0.8}},
            "3|test|+shape T allegro-3f": {"cases": cases, "rates": {"s3_top1": 0.0, "s3_top10": 0.0}},
            "3|test|swap robotiq-3f/allegro-3f": {"cases": cases, "rates": {"s3_top1": 0.25, "s3_top10": 0.5}}}
    path.write_text(json.dumps({"rows": rows}))
    return path


def test_compare_tables_each_hand_and_refuses_other_cases(tmp_path: Path) -> None:
    a, b = _run(tmp_path / "a.json", 111, 0.685), _run(tmp_path / "b.json", 111, 0.5)
    result = compare([("shipped", a), ("new", b)])
    assert result["hands"] == ["T allegro-3f", "U shadow-3f"]  # not the shape-order or swap rows
    md = markdown(result)
    assert "| shipped | 68.5 [59-76] / 90.0 | 50.0 [41-59] / 80.0 | 25.0 |" in md
    with pytest.raises(ValueError, match="not the same test"):
        compare([("shipped", a), ("fewer", _run(tmp_path / "c.json", 30, 0.5))])
