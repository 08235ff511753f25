"""Collision model per catalog hand (pieces, build time, the largest excess over the exact hulls), the
collision test's time per IK solution and the oracle's per candidate, on held-out objects.

Run: ``python benchmarks/collision.py [--objects 4] [--hands a,b]`` -> results/collision.json and a
section of docs/RESULTS.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import write_json, write_section
from grasp import TABLE, test_instances

from unigrasp.clouds.objects.instances import object_instance
from unigrasp.grasp.collision import collision_model, hand_collides
from unigrasp.grasp.force_closure import force_closure
from unigrasp.grasp.heuristics import enumerate_candidates
from unigrasp.grasp.oracle import Cloud, validate
from unigrasp.hands.sources.catalog import catalog, load_catalog_hand

CANDIDATES = 256  # force-closure candidates per object, as benchmarks/grasp.py's oracle row


def clouds(n: int) -> list[Cloud]:
    out = []
    for obj, scale in test_instances(n):
        try:
            rc = object_instance(obj, scale).cloud()
        except ValueError:
            continue  # a skipped (broken) object
        out.append(Cloud(rc.points, rc.normals))
        if len(out) == n:
            break
    return out


def bench(name: str, objects: list[Cloud]) -> dict[str, object]:
    hand = dataclasses.replace(load_catalog_hand(name), info={})
    t0 = time.perf_counter()
    model = collision_model(hand)
    build_ms = (time.perf_counter() - t0) * 1e3
    n_cand = n_valid = n_sol = 0
    oracle_s = coll_s = 0.0
    for cloud in objects:
        if hand.n_fingers <= 3:
            sets = enumerate_candidates(cloud.points, cloud.normals, hand.n_fingers, max_candidates=4000, seed=0)
        else:  # the paper's heuristics stop at 3: uniformly drawn sets, as the baseline does
            sets = np.random.default_rng(0).integers(0, len(cloud.points), (4000, hand.n_fingers))
        fc, _ = force_closure(cloud.points[sets], cloud.normals[sets], centroid=cloud.centroid, radius=cloud.radius)
        sets = sets[fc][:CANDIDATES]
        if not len(sets):
            continue
        validate(hand, cloud, sets[:8], support_plane=TABLE)  # warm
        t0 = time.perf_counter()
        v = validate(hand, cloud, sets, support_plane=TABLE)
        oracle_s += time.perf_counter() - t0
        n_cand += len(sets)
        n_valid += int(v.valid.sum())
        if v.ik is not None and v.ik.success.any():
            s = np.flatnonzero(v.ik.success)
            t0 = time.perf_counter()
            hand_collides(hand, v.ik.R[s], v.ik.t[s], v.ik.x[s], cloud.points, TABLE)
            coll_s += time.perf_counter() - t0
            n_sol += len(s)
    row = {"hand": name, "pieces": len(model.links), "links": len(model.groups), "build_ms": build_ms,
           "max_excess_mm": float(model.excess.max() * 1e3), "candidates": n_cand, "valid": n_valid,
           "oracle_ms_per_candidate": oracle_s * 1e3 / max(n_cand, 1),
           "collision_ms_per_solution": coll_s * 1e3 / max(n_sol, 1)}
    print(row, flush=True)
    return row


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--objects", type=int, default=4)
    ap.add_argument("--hands", default=",".join(catalog()))
    args = ap.parse_args()
    objects = clouds(args.objects)
    rows = [bench(name, objects) for name in args.hands.split(",")]
    write_json("collision", {"objects": len(objects), "candidates_per_object": CANDIDATES, "rows": rows})
    lines = [f"Collision model (exact hulls, decomposition with overlapping cuts; unigrasp/grasp/convex.py) and its "
             f"cost: {len(objects)} held-out objects, up to {CANDIDATES} force-closure candidates of each (heuristic "
             "sets; uniform ones for 4 and 5 fingers), table at z = 0. 'excess': upper bound of how far a piece "
             "reaches outside the exact hull (planes "
             "reduced on the big palms). Collision per IK solution: hand_collides on the oracle's IK successes.", "",
             "| hand | links | pieces | build (ms) | max excess (mm) | candidates | valid | oracle (ms / candidate) "
             "| collision (ms / solution) |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    lines += [f"| {r['hand']} | {r['links']} | {r['pieces']} | {r['build_ms']:.0f} | {r['max_excess_mm']:.1f} | "
              f"{r['candidates']} | {r['valid']} | {r['oracle_ms_per_candidate']:.2f} | "
              f"{r['collision_ms_per_solution']:.2f} |" for r in rows]
    write_section("Collision", "python benchmarks/collision.py", "\n".join(lines))


if __name__ == "__main__":
    main()
