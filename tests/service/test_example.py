"""The example script works against a real server, as the README says."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from servers import ROOT, Server


def test_example_round_trip_writes_a_picture(server: Server, tmp_path: Path) -> None:
    out = tmp_path / "grasps.png"
    r = subprocess.run([sys.executable, str(ROOT / "examples" / "grasp_catalog_hand.py"), "--url", server.url,
                        "--top-k", "2", "-o", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert '"grasps": 2' in r.stdout
    assert out.stat().st_size > 20_000
