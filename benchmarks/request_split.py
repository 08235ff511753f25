"""Where a network request's server time goes, piece by piece, in one process (benchmarks/request_split.py).

For one catalog hand and the service benchmark's held-out clouds, each request's pieces are timed as the
service runs them (``unigrasp.inference.predictor.predict`` with the shipped models): the graph's input
sampling (FPS), the ONNX session, force closure of the graph's whole ranked list (what ``stats.force_closure``
counts), the hand's shape order, and the verification (IK, collision) of the list; and the force closure
once more with the numpy reference of the compiled hull walk (``hull_quality_reference``), alternating with
it request by request on the same sets, so that their ratio is paired and the machine's drift cancels::

    python benchmarks/request_split.py --hand allegro-3f --rounds 5
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import ROOT, held_out_clouds, publish

PIECES = ("fps", "session", "closure", "closure_numpy", "shape_order", "verification")


def split(hand_name: str, clouds: int, rounds: int) -> dict[str, Any]:
    from training.data.generate import TABLE
    from unigrasp.grasp import force_closure as fc
    from unigrasp.grasp.baseline import Ranking, verify_rankings
    from unigrasp.grasp.oracle import Cloud
    from unigrasp.grasp.reach import in_shape_order
    from unigrasp.grasp.verify import closure_of, first_batch_for
    from unigrasp.hands.sources.catalog import load_catalog_hand
    from unigrasp.inference.hands import prepare_hand
    from unigrasp.inference.network_io import sample_centres
    from unigrasp.inference.predictor import warm_up
    from unigrasp.inference.pssn import OnnxHandEmbedder, PSSNNetwork
    from unigrasp.inference.sessions import read_manifest

    warm_up()
    _, good, _ = read_manifest(ROOT / "models")
    by_name = {m.name: m for m in good}
    hand = load_catalog_hand(hand_name)
    net = PSSNNetwork.load(by_name[f"unigrasp-pssn-{hand.n_fingers}f"])
    embedder = OnnxHandEmbedder.load(by_name["unigrasp-gripper-encoder"])
    prepared = prepare_hand(hand, embedder)
    if prepared.embedding is None:
        prepared.embedding = np.asarray(embedder.embed(prepared.clouds), dtype=np.float32)
    plane = (np.asarray(TABLE[0], dtype=float), float(TABLE[1]))
    times: dict[str, list[float]] = {k: [] for k in PIECES}
    agree = 0
    compiled = fc.hull_quality
    requests = [c for _ in range(rounds) for c in held_out_clouds(clouds)]
    for i, (_, p, n) in enumerate(requests):
        cloud = Cloud(p, n)
        t0 = time.perf_counter()
        sample_centres(p, net.npoints)
        times["fps"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        sets, scores = net(p.astype(np.float32), prepared.embedding, n.astype(np.float32))
        times["session"].append(time.perf_counter() - t0)
        results = {}
        for which in (("closure", "closure_numpy") if i % 2 == 0 else ("closure_numpy", "closure")):
            fc.hull_quality = compiled if which == "closure" else fc.hull_quality_reference
            try:
                t0 = time.perf_counter()
                results[which] = closure_of(cloud, sets)
                times[which].append(time.perf_counter() - t0)
            finally:
                fc.hull_quality = compiled
        ok, quality = results["closure"]
        agree += int(np.array_equal(ok, results["closure_numpy"][0]))
        ranking = Ranking(sets, scores, ok, quality, len(sets), "pssn")
        t0 = time.perf_counter()
        ranking = in_shape_order(hand, cloud, ranking, drop=True)
        times["shape_order"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        verify_rankings(hand, cloud, ranking, None, top_k=10, deadline=time.perf_counter() + 5.0,
                        support_plane=plane, seed=i, first_batch=first_batch_for(10))
        times["verification"].append(time.perf_counter() - t0)
    med = {k: 1e3 * float(np.median(v)) for k, v in times.items()}
    ratio = float(np.median(np.asarray(times["closure_numpy"]) / np.asarray(times["closure"])))
    return {"hand": hand_name, "fingers": hand.n_fingers, "requests": len(requests), "median_ms": med,
            "closure_numpy_over_compiled": ratio, "same_decisions": agree, "k": len(sets)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hand", action="append", help="catalog hand (repeatable; default allegro-3f)")
    ap.add_argument("--clouds", type=int, default=6, help="held-out objects (the service benchmark's first ones)")
    ap.add_argument("--rounds", type=int, default=5, help="passes over the clouds")
    args = ap.parse_args()
    rows = [split(h, args.clouds, args.rounds) for h in (args.hand or ["allegro-3f"])]
    head = " | ".join(PIECES)
    table = [f"| hand | fingers | requests | {head} | sum | force closure, numpy / compiled (paired) | "
             "same decisions |", "|---|---:|---:|" + "---:|" * (len(PIECES) + 3)]
    for r in rows:
        m = r["median_ms"]
        served = sum(m[k] for k in PIECES if k != "closure_numpy")
        table.append(f"| {r['hand']} | {r['fingers']} | {r['requests']} | "
                     + " | ".join(f"{m[k]:.1f}" for k in PIECES)
                     + f" | {served:.1f} | {r['closure_numpy_over_compiled']:.1f}x | "
                     f"{r['same_decisions']} of {r['requests']} |")
    table.append("\nMedians in ms per request, in one process, the shipped models (ONNX sessions with the process's "
                 "CPUs as threads; the service gives each request slot its share, measured level in section "
                 "\"Service\"), the list of K = "
                 f"{rows[0]['k']} sets per request; 'sum' adds the served pieces (closure_numpy is the same work "
                 "done by the numpy reference of the compiled hull walk, timed beside it on the same sets and "
                 "left out of the sum). Verification is the IK and collision check of the list in rank order "
                 "until 10 are valid, with the table as the support plane. Outside these pieces a request "
                 "also pays its HTTP, its JSON and the preprocessing (section \"Service\").")
    md = "\n".join(table)
    publish("request_split", "Request split", {"rows": rows}, md)
    print(md)


if __name__ == "__main__":
    main()
