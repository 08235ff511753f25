"""benchmarks/plot_ab.py: a picture of a paired A/B result, one panel per row."""

from __future__ import annotations

from pathlib import Path

import pytest

from benchmarks.plot_ab import plot


def test_a_result_becomes_a_png_with_a_panel_per_row(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    rows = [{"hand": h, "method": "pssn", "pairs_ms": [[1200.0, 990.0], [400.0, 410.0]]} for h in ("a", "b", "c")]
    out = tmp_path / "ab.png"
    plot({"benchmark": "x_ab", "timeout_ms": 1000, "rows": rows}, out)
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000
    from PIL import Image

    assert Image.open(out).size == (3 * 260, 280)  # 3 panels of 2.6 x 2.8 in at 100 dpi
