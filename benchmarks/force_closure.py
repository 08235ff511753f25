"""Force-closure throughput (pairs, triplets, 4-5 contacts) and agreement with scipy's LP and qhull.

Run: ``python benchmarks/force_closure.py`` -> results/force_closure.json and a section of docs/RESULTS.md.
"""

from __future__ import annotations

import sys
import time
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import time_call, write_json, write_section

from unigrasp.constants import MU_MULTI_FINGERS, MU_TWO_FINGERS
from unigrasp.grasp.force_closure import (
    _axis_directions,
    antipodal,
    contact_wrenches,
    hull_quality,
    hull_quality_reference,
    lp_inside,
    qhull_quality,
    wrench_quality,
)
from unigrasp.grasp.heuristics import enumerate_candidates

TARGET_PAIRS_PER_S = 2e6  # DESIGN section 9
TARGET_TRIPLETS_PER_S = 2e4


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def random_grasps(rng: np.random.Generator, B: int, k: int) -> tuple[np.ndarray, ...]:
    """Contacts on random ellipsoids (5 cm) with noisy outward normals; centroid and radius per candidate."""
    v = unit(rng.normal(size=(B, k, 3)))
    axes = rng.uniform(0.5, 1.5, size=(B, 1, 3))
    p = 0.05 * v * axes
    n = unit(v / axes + rng.uniform(0, 0.6, size=(B, 1, 1)) * rng.normal(size=v.shape))
    c = p.mean(axis=1)
    return p, n, c, np.linalg.norm(p - c[:, None], axis=-1).max(axis=1)


def walk_times(p: np.ndarray, n: np.ndarray, c: np.ndarray, r: Any, k: int, repeat: int = 5) -> dict[str, float]:
    """Median ms of the hull walk alone on the same wrenches: the compiled kernel and the numpy reference
    (one algorithm, two implementations), and their ratio."""
    B = len(p)
    W = contact_wrenches(p, n, MU_MULTI_FINGERS, c, r)
    D = _axis_directions(p, np.broadcast_to(c, (B, 3)), np.broadcast_to(np.asarray(r, dtype=float), (B,)))
    keep = 2 if k == 3 else 4
    compiled = time_call(partial(hull_quality, W, D, keep), repeat=repeat, warmup=1)["median_ms"]
    numpy_ms = time_call(partial(hull_quality_reference, W, D, keep), repeat=repeat, warmup=1)["median_ms"]
    return {"compiled_ms": compiled, "numpy_ms": numpy_ms, "speedup": numpy_ms / compiled}


def main() -> None:
    rng = np.random.default_rng(0)
    # pairs: the closed-form antipodal test
    B2 = 1_000_000
    p2, n2, _, _ = random_grasps(rng, B2, 2)
    t2 = time_call(lambda: antipodal(p2, n2, MU_TWO_FINGERS), repeat=15)
    pairs_per_s = B2 / (t2["median_ms"] / 1e3)
    print(f"antipodal: {pairs_per_s / 1e6:.2f} M pairs/s")

    # 3..5 contacts: random grasps, and heuristic-passing triplets of a 2048-point sphere cloud
    sphere = unit(rng.normal(size=(2048, 3)))
    idx = enumerate_candidates(0.05 * sphere, sphere, 3, max_candidates=16384, seed=0)
    rows: list[dict[str, Any]] = []
    makers: tuple[tuple[str, int, int, Any], ...] = (
        ("random triplets", 3, 16384, lambda: random_grasps(rng, 16384, 3)),
        ("sphere-cloud triplets passing the heuristics", 3, len(idx),
         lambda: (0.05 * sphere[idx], sphere[idx], np.zeros(3), 0.05)),
        ("random 4 contacts", 4, 4096, lambda: random_grasps(rng, 4096, 4)),
        ("random 5 contacts", 5, 4096, lambda: random_grasps(rng, 4096, 5)),
    )
    for label, k, B, make in makers:
        args = make()
        tq = time_call(partial(wrench_quality, args[0], args[1], MU_MULTI_FINGERS, args[2], args[3]), repeat=5,
                       warmup=1)
        Q = wrench_quality(args[0], args[1], MU_MULTI_FINGERS, args[2], args[3])
        walk = walk_times(args[0], args[1], args[2], args[3], k=k)
        rows.append({"case": label, "k": k, "B": B, "per_s": B / (tq["median_ms"] / 1e3),
                     "inside": float(np.mean(Q > 0)), "time": tq, "walk": walk})
        print(f"{label}: {rows[-1]['per_s']:.0f} /s, {100 * rows[-1]['inside']:.1f} % inside, walk {walk}")
    # the service's batch: one request's 256 ranked triplets, and a verification batch of 8
    small: list[dict[str, Any]] = []
    rng_small = np.random.default_rng(1)  # its own draws: the agreement cases below stay those of earlier runs
    for B in (8, 256):
        p, n, c, r = random_grasps(rng_small, B, 3)
        small.append({"B": B, "k": 3, "walk": walk_times(p, n, c, r, k=3, repeat=41)})
        print(f"{B} triplets: {small[-1]['walk']}")

    # agreement: decision vs scipy LP, Q vs qhull (exact facet offsets)
    agree: list[dict[str, Any]] = []
    sub = idx[rng.permutation(len(idx))[:500]]
    sets: list[tuple[str, int, int, int, Any]] = [
            ("random", 3, 2000, 400, random_grasps(rng, 2000, 3)),
            ("sphere cloud, heuristics", 3, 500, 150,
             (0.05 * sphere[sub], sphere[sub], np.zeros((500, 3)), np.full(500, 0.05))),
            ("random", 4, 1000, 200, random_grasps(rng, 1000, 4)),
            ("random", 5, 1000, 100, random_grasps(rng, 1000, 5))]
    for label, k, B_lp, B_hull, (p, n, c, r) in sets:
        W = contact_wrenches(p, n, MU_MULTI_FINGERS, c, r)
        Q = wrench_quality(p, n, MU_MULTI_FINGERS, c, r)
        ref = np.array([lp_inside(w) for w in W])
        t0 = time.perf_counter()
        R = qhull_quality(W[:B_hull])
        hull_ms = (time.perf_counter() - t0) / B_hull * 1e3
        ins = R > 0
        rel = Q[:B_hull][ins] / R[ins] - 1.0
        agree.append({"case": label, "k": k, "lp_cases": B_lp, "lp_agreement": float(np.mean((Q > 0) == ref)),
                      "hull_cases": B_hull, "hull_inside": int(ins.sum()),
                      "hull_decision_agreement": float(np.mean((Q[:B_hull] > 0) == ins)),
                      "q_exact_fraction": float(np.mean(rel < 1e-6)), "q_rel_excess_p99": float(np.quantile(rel, 0.99)),
                      "q_rel_excess_max": float(rel.max()), "q_below_exact": int(np.sum(rel < -1e-6)),
                      "qhull_ms_per_candidate": hull_ms})
        print(agree[-1])

    tri = rows[0]["per_s"]
    write_json("force_closure", {
        "targets": {"pairs_per_s": TARGET_PAIRS_PER_S, "triplets_per_s": TARGET_TRIPLETS_PER_S},
        "met": {"pairs": pairs_per_s >= TARGET_PAIRS_PER_S, "triplets": tri >= TARGET_TRIPLETS_PER_S},
        "single_process": True,
        "antipodal": {"B": B2, "pairs_per_s": pairs_per_s, "time": t2}, "wrench_quality": rows,
        "small_batches": small, "agreement": agree})
    table = ["| what | B | throughput (median of repeats, 1 process) | target | walk ms, compiled | "
             "walk ms, numpy reference | ratio |", "|---|---:|---:|---:|---:|---:|---:|",
             f"| antipodal test, 2 contacts | {B2} | {pairs_per_s / 1e6:.2f} M pairs/s | >= 2 M/s | | | |"]
    for row in rows:
        target = ">= 20 k/s" if row["k"] == 3 else "-"
        w = row["walk"]
        table.append(f"| wrench quality, {row['case']} ({100 * row['inside']:.0f} % inside) | {row['B']} | "
                     f"{row['per_s'] / 1e3:.1f} k/s | {target} | {w['compiled_ms']:.1f} | {w['numpy_ms']:.1f} | "
                     f"{w['speedup']:.1f}x |")
    for row in small:
        w = row["walk"]
        table.append(f"| hull walk, random triplets (a service batch) | {row['B']} | | | {w['compiled_ms']:.2f} | "
                     f"{w['numpy_ms']:.2f} | {w['speedup']:.1f}x |")
    table += ["", "| cases | k | decision = scipy LP | decision = qhull | Q exact (qhull) | Q excess p99 | "
              "Q excess max | qhull ms/candidate |", "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for a in agree:
        table.append(f"| {a['case']} | {a['k']} | {100 * a['lp_agreement']:.2f} % of {a['lp_cases']} | "
                     f"{100 * a['hull_decision_agreement']:.1f} % of {a['hull_cases']} | "
                     f"{100 * a['q_exact_fraction']:.1f} % of {a['hull_inside']} inside | "
                     f"{100 * a['q_rel_excess_p99']:.2f} % | {100 * a['q_rel_excess_max']:.2f} % | "
                     f"{a['qhull_ms_per_candidate']:.2f} |")
    table.append("\nThroughput is wrench_quality end to end (wrenches, start directions, the compiled walk). The walk "
                 "columns time the hull walk alone on the same wrenches: the compiled kernel "
                 "(unigrasp/grasp/fc_kernel.py) against the numpy reference it was written from "
                 "(hull_quality_reference, the same algorithm batched in numpy).")
    table.append("\nQ is an upper bound of the exact distance (local searches on the polar polytope); 'excess' is "
                 "Q / Q_qhull - 1 over the inside cases.")
    write_section("Force closure", "python benchmarks/force_closure.py", "\n".join(table))


if __name__ == "__main__":
    main()
