"""Two exports of the same networks, run alternately in one process: time, score differences, top-10 sets.

For a change to the graphs' form that keeps the weights (e.g. the set stages' masks and geometry in matmul
form, session 22): folder A (the graphs before, e.g. ``git archive <commit> models | tar -x -C /tmp/a``)
against folder B (after), each PSSN file both name. Per file, on the export's fixture clouds (box, cylinder,
sphere) with seeded random hand features: the median ONNX Runtime session time of each (A and B alternate
call by call, so both see the same machine), B's time over A's, the largest score difference over the sets
both keep, and whether the top-10 sets are equal::

    python benchmarks/graph_ab.py --a /tmp/models-before --b models --threads 2 --repeats 10 \\
        --section "Graph forms" --name graph_ab
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import publish
from model_export.parity import fixture_clouds, same_set_error, session, top_sets
from unigrasp.inference.network_io import network_inputs


def compare(a: Path, b: Path, file: str, threads: int, repeats: int) -> dict[str, object]:
    entry = next(m for m in json.loads((b / "manifest.json").read_text())["models"] if m["file"] == file)
    npoints = [int(v) for v in entry["npoints"]]
    sessions = {"a": session(a / file, threads), "b": session(b / file, threads)}
    rng = np.random.default_rng(0)
    ms: dict[str, list[float]] = {"a": [], "b": []}
    diff, equal, runs = 0.0, 0, 0
    clouds = fixture_clouds()
    for rep in range(repeats + 1):
        for points, normals in clouds.values():
            feeds = network_inputs(points, rng.normal(size=768).astype(np.float32), npoints, normals)
            out = {}
            for name in ("a", "b") if rep % 2 == 0 else ("b", "a"):  # who goes first alternates too
                t0 = time.perf_counter()
                out[name] = sessions[name].run(None, feeds)
                if rep > 0:  # the first round warms both sessions up
                    ms[name].append((time.perf_counter() - t0) * 1e3)
            if rep == 0:
                continue
            (sa, qa), (sb, qb) = ((out[n][0][0], out[n][1][0]) for n in ("a", "b"))
            diff = max(diff, same_set_error(sb, qb, sa, qa))
            equal += int(top_sets(sa, qa) == top_sets(sb, qb))
            runs += 1
    ma, mb = float(np.median(ms["a"])), float(np.median(ms["b"]))
    return {"file": file, "threads": threads, "runs": runs, "a_ms": ma, "b_ms": mb, "ratio": mb / ma,
            "max_score_diff": diff, "top10_equal_share": equal / runs,
            "a_sha256": next(m["sha256"] for m in json.loads((a / "manifest.json").read_text())["models"]
                             if m["file"] == file), "b_sha256": entry["sha256"]}


def markdown(rows: list[dict[str, object]], a: Path, b: Path) -> str:
    lines = ["| graph | threads | runs | A ms, median | B ms, median | B / A | max score difference | top 10 equal |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['file']} | {r['threads']} | {r['runs']} | {r['a_ms']:.1f} | {r['b_ms']:.1f} | "
                     f"{r['ratio']:.2f} | {r['max_score_diff']:.1e} | {100 * float(r['top10_equal_share']):.0f} % |")
    lines += ["", f"A: `{a}`, B: `{b}` (sha256 of each file in results/). ONNX Runtime sessions as the export's "
              "parity test opens them, a batch of one, L = 2048 (the fixture clouds), A and B called alternately "
              "on the same inputs; the first round of each is left out."]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--a", type=Path, required=True, help="the models folder before")
    ap.add_argument("--b", type=Path, required=True, help="the models folder after")
    ap.add_argument("--threads", type=int, nargs="+", default=[2])
    ap.add_argument("--repeats", type=int, default=10, help="rounds over the 3 fixture clouds")
    ap.add_argument("--name", default="graph_ab")
    ap.add_argument("--section", default="Graph forms")
    args = ap.parse_args()
    files = sorted(m["file"] for m in json.loads((args.b / "manifest.json").read_text())["models"]
                   if m["role"] == "pssn" and (args.a / m["file"]).is_file())
    rows = [compare(args.a, args.b, f, t, args.repeats) for t in args.threads for f in files]
    table = markdown(rows, args.a, args.b)
    publish(args.name, args.section, {"a": str(args.a), "b": str(args.b), "rows": rows}, table)
    print(table)


if __name__ == "__main__":
    main()
