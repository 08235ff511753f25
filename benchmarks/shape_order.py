"""The shape order (unigrasp.grasp.reach) in the service's predictor, in process, on the service benchmark's requests.

    python benchmarks/shape_order.py [--models models] [--methods pssn baseline] [--hands allegro-3f ...]

Each request (the six held-out 8-view clouds at their 10 cm scale, seeds 0..11, the table, top 10, a 5 s
budget, as benchmarks/service.py sends them) is answered three ways in turn by
``unigrasp.inference.predictor.predict``: the ranker's sets as ranked, in shape order, and in shape order with
the sets that do not fit left out where the hand's shape index covers it (what the service does). For method
pssn the network's fallback (the baseline's ranking) is ordered the same way. One process, no HTTP: the wall
time of ``predict``. Writes results/shape_order.json and the "Shape order" section of docs/RESULTS.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from common import ROOT, held_out_clouds, write_json, write_section

sys.path.insert(0, str(ROOT))  # the service package, not benchmarks/service.py beside this file

from service.models import load_models
from unigrasp.hands.sources.catalog import load_catalog_hand
from unigrasp.inference import predictor as P  # noqa: N812 (the module is patched: P.AfterNetwork)
from unigrasp.inference.hands import prepare_hand

TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)
WAYS = {"A": "as ranked", "B": "shape order", "C": "shape order, misfits left out (shipped)"}


def _after(shape_order: bool, drop: bool) -> type[P.AfterNetwork]:
    """AfterNetwork whose baseline orders (or not) the same way."""

    @dataclasses.dataclass
    class After(P.AfterNetwork):
        baseline: P.BaselineRanker = dataclasses.field(
            default_factory=lambda: P.BaselineRanker(shape_order=shape_order, drop_misfits=drop))

    return After


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--models", type=Path, default=ROOT / "models")
    ap.add_argument("--methods", nargs="+", default=["pssn", "baseline"])
    ap.add_argument("--hands", nargs="+", default=["allegro-3f", "jaco-3f", "robotiq-3f", "shadow-3f"])
    ap.add_argument("--requests", type=int, default=12)
    args = ap.parse_args()
    models = load_models(args.models)
    network = models.rankers.get("pssn")
    rankers: dict[str, dict[str, tuple[Any, type[P.AfterNetwork]]]] = {
        "baseline": {"A": (P.BaselineRanker(shape_order=False), P.AfterNetwork),
                     "B": (P.BaselineRanker(drop_misfits=False), P.AfterNetwork),
                     "C": (P.BaselineRanker(), P.AfterNetwork)}}
    if network is not None:
        rankers["pssn"] = {"A": (dataclasses.replace(network, shape_order=False), _after(False, False)),
                           "B": (dataclasses.replace(network, drop_misfits=False), _after(True, False)),
                           "C": (dataclasses.replace(network, shape_order=True, drop_misfits=True), _after(True, True))}
    clouds = held_out_clouds(6)
    shipped = P.AfterNetwork
    rows: list[dict[str, Any]] = []
    try:
        for name in args.hands:
            prepared = prepare_hand(load_catalog_hand(name), models.embedder)
            for method in args.methods:
                for ranker, after in rankers[method].values():  # warm each way once
                    P.AfterNetwork = after
                    P.predict(prepared, clouds[0][1], clouds[0][2], ranker, top_k=10, timeout_s=5.0,
                              support_plane=TABLE, seed=99)
                for i in range(args.requests):  # requests, each answered the three ways in turn
                    _, pts, nrm = clouds[i % len(clouds)]
                    for way, (ranker, after) in rankers[method].items():
                        P.AfterNetwork = after
                        t0 = time.perf_counter()
                        pr = P.predict(prepared, pts, nrm, ranker, top_k=10, timeout_s=5.0, support_plane=TABLE,
                                       seed=i)
                        rows.append({"hand": name, "method": method, "request": i, "way": way,
                                     "ms": (time.perf_counter() - t0) * 1e3, "grasps": len(pr.grasps),
                                     "from_network": sum(g.source == "pssn" for g in pr.grasps),
                                     "checked": pr.evaluated})
    finally:
        P.AfterNetwork = shipped
    summary = []
    for name in args.hands:
        for method in args.methods:
            for way in WAYS:
                rs = [r for r in rows if r["hand"] == name and r["method"] == method and r["way"] == way]
                ms = np.array([r["ms"] for r in rs])
                summary.append({"hand": name, "method": method, "way": WAYS[way], "p50_ms": float(np.median(ms)),
                                "max_ms": float(ms.max()), "all_10": float(np.mean([r["grasps"] >= 10 for r in rs])),
                                "grasps_median": float(np.median([r["grasps"] for r in rs])),
                                "from_network_median": float(np.median([r["from_network"] for r in rs])),
                                "checked_median": float(np.median([r["checked"] for r in rs]))})
    lines = ["| hand | method | order | p50 ms | max ms | all 10 found | grasps (median) | from the network (median) "
             "| sets checked (median) |", "|---|---|---|---:|---:|---:|---:|---:|---:|"]
    for s in summary:
        lines.append(f"| {s['hand']} | {s['method']} | {s['way']} | {s['p50_ms']:.0f} | {s['max_ms']:.0f} | "
                     f"{s['all_10']:.0%} | {s['grasps_median']:g} | {s['from_network_median']:g} | "
                     f"{s['checked_median']:g} |")
    table = "\n".join(lines)
    print(table)
    write_json("shape_order", {"models": str(args.models), "requests": args.requests, "summary": summary,
                               "rows": rows})
    write_section("Shape order", "python benchmarks/shape_order.py",
                  f"{args.requests} requests per hand and method (the service benchmark's clouds and seeds, the "
                  "table, top 10, 5 s), each answered the three ways in turn, in one process:\n\n" + table)


if __name__ == "__main__":
    main()
