"""The network's list searched hard or given up where the IK reaches none of it, paired request by request.

With ``method: pssn`` the service checks the network's ranked sets with a quick pass, and the sets it rejects
get the oracle's full search; while grasps are missing the baseline's ranking follows (``AfterNetwork``).
``predict(search_unreached=True)`` runs that full search whatever the quick pass found, ``False`` (the
service's default since session 26) only where the quick pass's IK solved at least one of the network's sets.
Both run here in one process on the same hands, clouds and seeds, the two alternating request by request
(which goes first alternates too), through the service's own ``predict`` with the shipped models, so the
machine's drift cancels out of the ratio::

    python benchmarks/unreached_ab.py --hands inspire-hand fourier-hand psyonic-hand g1-dex3-hand shadow allegro

Hands: catalog names or the held-out hands (``unigrasp.hands.sources.heldout``). Writes
results/unreached_ab.json and the section "Unreached network lists" of docs/RESULTS.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import numpy as np
from common import ROOT, held_out_clouds, publish

TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hands", nargs="+", required=True)
    ap.add_argument("--objects", type=int, default=6, help="held-out objects (the service benchmark's clouds)")
    ap.add_argument("--rounds", type=int, default=2, help="passes over the clouds (requests = objects x rounds)")
    ap.add_argument("--timeout-ms", type=int, default=5000)
    ap.add_argument("--name", default="unreached_ab")
    args = ap.parse_args()

    sys.path.insert(0, str(ROOT))
    from service.models import load_models
    from training.data.hands import load_dataset_hand
    from unigrasp.inference.hands import prepare_hand
    from unigrasp.inference.predictor import predict, warm_up

    warm_up()
    models = load_models(ROOT / "models")
    clouds = held_out_clouds(args.objects) * args.rounds
    rows: list[dict[str, Any]] = []
    for name in args.hands:
        hand = load_dataset_hand(name)
        t0 = time.perf_counter()
        prepared = prepare_hand(hand, models.embedder)
        prepare_s = time.perf_counter() - t0
        ranker = models.ranker("pssn", hand.n_fingers)
        # before: every list searched (search_unreached=True); after: an unreached network list given up
        out: dict[bool, dict[str, list[float]]] = {d: {"ms": [], "grasps": [], "baseline": []} for d in (False, True)}
        for i, (_, p, n) in enumerate(clouds):
            for after in ((False, True) if i % 2 == 0 else (True, False)):
                t0 = time.perf_counter()
                res = predict(prepared, p, n, ranker, top_k=10, timeout_s=args.timeout_ms / 1e3,
                              support_plane=TABLE, seed=i, search_unreached=not after)
                out[after]["ms"].append((time.perf_counter() - t0) * 1e3)
                out[after]["grasps"].append(len(res.grasps))
                out[after]["baseline"].append(sum(g.source == "baseline" for g in res.grasps))
        before, after = np.array(out[False]["ms"]), np.array(out[True]["ms"])
        row = {"hand": name, "fingers": hand.n_fingers, "requests": len(clouds), "prepare_s": prepare_s,
               **{f"{k}_{w}": v for w, d in (("before", False), ("after", True)) for k, v in (
                   ("p50_ms", float(np.median(out[d]["ms"]))), ("p99_ms", float(np.percentile(out[d]["ms"], 99))),
                   ("grasps_median", float(np.median(out[d]["grasps"]))),
                   ("all10", float(np.mean(np.array(out[d]["grasps"]) >= 10))),
                   ("baseline_grasps", float(np.sum(out[d]["baseline"]))),
                   ("grasps_total", float(np.sum(out[d]["grasps"]))))},
               "paired_ratio_median": float(np.median(after / before)),
               "pairs_ms": [[b, a] for b, a in zip(before.tolist(), after.tolist(), strict=True)]}
        rows.append(row)
        print({k: v for k, v in row.items() if k != "pairs_ms"}, flush=True)
    head = ("| hand | fingers | requests | before: p50 / p99 ms | after: p50 / p99 ms | paired after/before, median "
            "| grasps median, before / after | all 10, before / after | grasps from the baseline, before / after |")
    lines = [head, "|" + " --- |" * 9]
    for r in rows:
        lines.append(f"| {r['hand']} | {r['fingers']} | {r['requests']} | {r['p50_ms_before']:.0f} / "
                     f"{r['p99_ms_before']:.0f} | {r['p50_ms_after']:.0f} / {r['p99_ms_after']:.0f} | "
                     f"{r['paired_ratio_median']:.2f} | {r['grasps_median_before']:.0f} / "
                     f"{r['grasps_median_after']:.0f} | {100 * r['all10_before']:.0f} / "
                     f"{100 * r['all10_after']:.0f} % | "
                     f"{r['baseline_grasps_before']:.0f} of {r['grasps_total_before']:.0f} / "
                     f"{r['baseline_grasps_after']:.0f} of {r['grasps_total_after']:.0f} |")
    lines += ["", f"method pssn through `predict` (the service's path) with the shipped models, top 10, budget "
              f"{args.timeout_ms} ms, table at z = 0, {args.objects} held-out objects' 8-view clouds x {args.rounds}; "
              "'before': the network's list always gets the full search of what its quick pass rejected "
              "(`search_unreached=True`); 'after': not where the quick pass's IK solved none of its sets (the "
              "default); the two alternate request by request in one process."]
    table = "\n".join(lines)
    print(table)
    publish(args.name, "Unreached network lists", {"rows": rows, "timeout_ms": args.timeout_ms,
                                                "objects": args.objects, "rounds": args.rounds}, table)


if __name__ == "__main__":
    main()
