"""Shared helpers of the benchmarks: timing, machine facts, writing results/*.json and docs/RESULTS.md."""

from __future__ import annotations

import json
import os
import platform
import re
import sys
import time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"
RESULTS_MD = ROOT / "docs" / "RESULTS.md"


def held_out_clouds(n: int) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(instance id, points, normals) of n held-out objects (test split) at their 10 cm scale: 8-view clouds,
    L = 2048, mesh normals (the service benchmarks' clouds)."""
    from unigrasp.clouds.objects.instances import iter_instances

    out = []
    for inst in iter_instances("test"):
        if inst.scale_index != 1:
            continue
        c = inst.cloud()
        out.append((inst.instance_id, c.points, c.normals))
        if len(out) >= n:
            break
    return out


def time_call(fn: Callable[[], object], repeat: int = 30, warmup: int = 3) -> dict[str, float]:
    """Run ``fn`` repeatedly; return median / min / p90 wall time in milliseconds."""
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append((time.perf_counter() - t) * 1e3)
    a = np.array(ts)
    return {"median_ms": float(np.median(a)), "min_ms": float(a.min()), "p90_ms": float(np.percentile(a, 90)),
            "repeat": repeat}


def machine() -> dict[str, object]:
    import numpy

    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {"python": sys.version.split()[0], "numpy": numpy.__version__, "platform": platform.platform(),
            "cpus": cpus, "processor": platform.processor() or platform.machine()}


def write_json(name: str, payload: dict[str, object]) -> Path:
    RESULTS.mkdir(exist_ok=True)
    payload = {"benchmark": name, "date": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
               "machine": machine(), **payload}
    path = RESULTS / f"{name}.json"
    path.write_text(json.dumps(payload, indent=2) + "\n")
    return path


def write_section(name: str, command: str, table_md: str) -> None:
    """Replace (or add) the section ``## name`` of docs/RESULTS.md with the command and the table."""
    RESULTS_MD.parent.mkdir(exist_ok=True)
    text = RESULTS_MD.read_text() if RESULTS_MD.exists() else (
        "# Measured results\n\nEvery table here is written by the benchmark command above it, on the machine "
        "it names. Medians of repeated runs; ratios are from the same run.\n"
    )
    m = machine()
    when = datetime.now(UTC).strftime("%Y-%m-%d")
    section = (f"## {name}\n\nCommand: `{command}` ({when}; {m['cpus']} CPUs, {m['processor']}, "
               f"Python {m['python']}, numpy {m['numpy']})\n\n{table_md.strip()}\n")
    pattern = re.compile(rf"^## {re.escape(name)}\n.*?(?=^## |\Z)", re.S | re.M)
    text = pattern.sub(section + "\n", text) if pattern.search(text) else text.rstrip() + "\n\n" + section
    RESULTS_MD.write_text(text.rstrip() + "\n")


def publish(name: str, section: str, payload: dict[str, object], table_md: str) -> None:
    """results/<name>.json from ``payload`` and the section ``## section`` of docs/RESULTS.md with ``table_md``,
    under the command line this process was started with."""
    write_json(name, payload)
    write_section(section, "python benchmarks/" + " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]), table_md)


def from_root(path: Path) -> Path:
    """A path given on the command line, relative to the repository root unless absolute."""
    return path if path.is_absolute() else ROOT / path


def publish_with_chart(name: str, section: str, payload: dict[str, object], table_md: str, png: Path | None,
                       plot: Callable[[dict[str, object], Path], None]) -> None:
    """:func:`publish`, with ``plot(payload, png)`` drawn first and named under the table when ``png`` is
    given; prints the table."""
    if png is not None:
        plot(payload, from_root(png))
        table_md += f"\n\nThe same as a chart: {png}."
    publish(name, section, payload, table_md)
    print(table_md)
