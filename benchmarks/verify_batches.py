"""The verifier's batch schedule, old against new in one run: every batch 64 sets, or a first batch sized to
the request (2 x top_k) doubling up to 64 (``unigrasp.grasp.verify.batch_sizes``).

In process (no HTTP, so only the grasp path differs): the shipped models' ranker (``pssn``) and the analytic
one (``baseline``), a 2- and a 3-finger hand, 8-view clouds of held-out objects at L = 2048 with mesh normals
(the service benchmark's), top 10, table at z = 0, 5 s. The two schedules alternate request by request on
the same clouds and seeds. Reported per row: median and p90 of ``predict``'s total, of its verification
part, the sets the verifier checked, and how often all 10 were found.

Run: ``python benchmarks/verify_batches.py [--requests 12] [--models models]`` -> results/verify_batches.json
and the section "Verification batches" of docs/RESULTS.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import ROOT, held_out_clouds, write_json, write_section
from service.models import load_models
from unigrasp.grasp.verify import BATCH, first_batch_for
from unigrasp.hands.sources.catalog import load_catalog_hand
from unigrasp.inference.hands import prepare_hand
from unigrasp.inference.predictor import predict

HANDS = ("panda-hand", "allegro-3f")
TOP_K = 10
TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--requests", type=int, default=12)
    ap.add_argument("--objects", type=int, default=6)
    ap.add_argument("--models", type=Path, default=ROOT / "models")
    args = ap.parse_args()
    models = load_models(args.models)
    clouds = [(p, n) for _, p, n in held_out_clouds(args.objects)]
    schedules = {f"every batch {BATCH}": 0, f"first {first_batch_for(TOP_K)}, doubling": first_batch_for(TOP_K)}
    rows: list[dict[str, Any]] = []
    for name in HANDS:
        prepared = prepare_hand(load_catalog_hand(name), models.embedder)
        for method in ("pssn", "baseline"):
            ranker = models.rankers.get(method)
            if ranker is None:
                continue
            samples: dict[str, list[tuple[float, float, int, int]]] = {s: [] for s in schedules}
            for i in range(args.requests + 1):  # the first round warms the caches and is dropped
                pts, nrm = clouds[i % len(clouds)]
                for label, first in schedules.items():
                    p = predict(prepared, pts, nrm, ranker, top_k=TOP_K, timeout_s=5.0, support_plane=TABLE,
                                seed=i, first_batch=first)
                    if i:
                        samples[label].append((p.timing_ms["total"], p.timing_ms["ik"], p.evaluated, len(p.grasps)))
            for label, vals in samples.items():
                a = np.array(vals, dtype=float)
                rows.append({"hand": name, "method": method, "schedule": label, "requests": len(a),
                             "p50_ms": float(np.median(a[:, 0])), "p90_ms": float(np.percentile(a[:, 0], 90)),
                             "verify_p50_ms": float(np.median(a[:, 1])), "checked_median": float(np.median(a[:, 2])),
                             "found_all": float(np.mean(a[:, 3] >= TOP_K))})
                print(rows[-1], flush=True)
    write_json("verify_batches", {"top_k": TOP_K, "objects": args.objects, "rows": rows})
    lines = ["In process, the shipped models (`pssn`) and the analytic ranker (`baseline`), held-out 8-view clouds "
             f"(L = 2048, mesh normals, {args.objects} objects in rotation), top {TOP_K}, table at z = 0, 5 s; the "
             "two schedules alternate request by request on the same clouds and seeds. Times are `predict`'s "
             "(preprocess, ranking, verification); 'checked': sets the verifier ran IK on.", "",
             "| hand | method | schedule | requests | p50 ms | p90 ms | verification p50 ms | checked (median) | "
             "all 10 found |", "|---|---|---|---:|---:|---:|---:|---:|---:|"]
    lines += [f"| {r['hand']} | {r['method']} | {r['schedule']} | {r['requests']} | {r['p50_ms']:.0f} | "
              f"{r['p90_ms']:.0f} | {r['verify_p50_ms']:.0f} | {r['checked_median']:.0f} | {r['found_all']:.0%} |"
              for r in rows]
    write_section("Verification batches", "python benchmarks/verify_batches.py", "\n".join(lines))


if __name__ == "__main__":
    main()
