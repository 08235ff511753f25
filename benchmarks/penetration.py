"""An independent penetration audit of the baseline's grasps: how deep each returned grasp's hand goes into
the object, measured with trimesh's signed distance against the object's mesh (no code shared with
unigrasp.grasp.collision, which tests convex pieces against the cloud).

Each plan is ``plan_baseline`` as benchmarks/baseline.py runs it (held-out objects, a table at z = 0, top 5).
For every grasp it returns, every link of the hand is posed (``Hand.meshes_at`` at the grasp's joint values,
then the grasp's root pose), 400 points are sampled on each link's surface, and their signed distance to the
object mesh is taken (positive inside). The deepest sample within 1 cm of a contact point ("near": where
the collision test allows its 5 mm contact tolerance to the touching finger) and elsewhere ("far": 2 mm
allowed) are recorded per grasp, with which points of the tips touch (pad centres, or the distal / rolled
points). ``--before`` runs the same plans with an earlier checkout too (a ``git worktree``), plan by plan in
turn, so the two are audited on the same objects.

Run: ``python benchmarks/penetration.py [--hands robotiq-3f panda-hand] [--procedural 4] [--objects 12]
[--before /tmp/before]`` -> results/penetration.json and the section "Penetration audit" of docs/RESULTS.md.
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.baseline_ab import _init, code_root  # a spawned worker on a given checkout's code
from benchmarks.common import ROOT, write_json, write_section

NEAR_M = 0.01  # the collision test's contact region (unigrasp.grasp.collision.CONTACT_REGION_M)
DEEP_M = 0.003  # "deeper than 3 mm": issue 9's audit threshold
SAMPLES = 400


def _audit(job: tuple[str, str, int]) -> dict[str, Any]:
    """Plan one (hand, object, scale) with the worker's checkout and audit every grasp it returns."""
    # the dataset's hand loader before benchmarks.grasp, which puts benchmarks/ (and its training.py) on the path
    from training.data.hands import load_dataset_hand  # noqa: I001
    import trimesh

    from benchmarks.grasp import TABLE
    from unigrasp.clouds.objects.instances import object_instance
    from unigrasp.grasp.baseline import plan_baseline

    hand_name, obj, scale = job
    hand = load_dataset_hand(hand_name)
    inst = object_instance(obj, scale)
    cloud = inst.cloud()
    res = plan_baseline(hand, cloud.points, None, top_k=5, support_plane=TABLE, timeout_s=10.0)
    grasps = []
    for g in res.grasps:
        contacts = cloud.points[g.indices]
        near_d, far_d, lowest = 0.0, 0.0, np.inf
        for piece in hand.meshes_at(g.x).values():
            pts = trimesh.sample.sample_surface(piece, SAMPLES, seed=0)[0] @ g.R.T + g.t
            depth = trimesh.proximity.signed_distance(inst.mesh, pts)  # > 0 inside the object
            near = np.linalg.norm(pts[:, None] - contacts[None], axis=-1).min(axis=1) < NEAR_M
            if near.any():
                near_d = max(near_d, float(depth[near].max()))
            if (~near).any():
                far_d = max(far_d, float(depth[~near].max()))
            lowest = min(lowest, float((piece.vertices @ g.R.T + g.t)[:, 2].min()))
        other = g.pads is not None and not np.allclose(g.pads, hand.tip_offsets)
        grasps.append({"near_mm": near_d * 1e3, "far_mm": far_d * 1e3, "lowest_mm": lowest * 1e3,
                       "other_pads": bool(other)})
    return {"hand": hand_name, "object": obj, "scale": scale, "grasps": grasps, "code": code_root()}


def summarise(rows: list[dict[str, Any]], hands: list[str]) -> list[dict[str, Any]]:
    out = []
    for h in hands:
        gs = [g for r in rows if r["hand"] == h or (h == "procedural" and r["hand"].startswith("proc"))
              for g in r["grasps"]]
        for kind, sel in (("all", gs), ("pad centres", [g for g in gs if not g["other_pads"]]),
                          ("other points", [g for g in gs if g["other_pads"]])):
            if not sel:
                continue
            near = np.array([g["near_mm"] for g in sel])
            far = np.array([g["far_mm"] for g in sel])
            out.append({"hand": h, "points": kind, "grasps": len(sel),
                        "deep": int(((near > DEEP_M * 1e3) | (far > DEEP_M * 1e3)).sum()),
                        "deep_near": int((near > DEEP_M * 1e3).sum()), "deep_far": int((far > DEEP_M * 1e3).sum()),
                        "near_p90_mm": float(np.percentile(near, 90)), "deepest_mm": float(max(near.max(), far.max()))})
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--hands", nargs="*", default=["robotiq-3f", "panda-hand", "allegro-3f"])
    ap.add_argument("--procedural", type=int, default=4, help="3-finger grippers of benchmarks/baseline.py's stream")
    ap.add_argument("--objects", type=int, default=12, help="the first held-out objects of benchmarks/baseline.py")
    ap.add_argument("--before", type=Path, default=None, help="a checkout of earlier code, audited on the same plans")
    ap.add_argument("--name", default="penetration")
    args = ap.parse_args()
    from benchmarks.baseline import procedural_3f
    from benchmarks.grasp import held_out_objects

    objects = held_out_objects(args.objects)
    procs = procedural_3f(args.procedural)
    jobs = [(h, o, s) for h in [*args.hands, *procs] for o, s in objects]
    spawn = multiprocessing.get_context("spawn")
    sides = {"after": ROOT} | ({"before": args.before.resolve()} if args.before else {})
    pools = {k: ProcessPoolExecutor(1, spawn, _init, (str(root),)) for k, root in sides.items()}
    rows: dict[str, list[dict[str, Any]]] = {k: [] for k in sides}
    try:
        for job in tqdm(jobs, desc="plans audited", unit="plan"):
            futures = {k: p.submit(_audit, job) for k, p in pools.items()}  # both sides at once, one core each
            for k, f in futures.items():
                rows[k].append(f.result())
    finally:
        for p in pools.values():
            p.shutdown()
    names = [*args.hands, *(["procedural"] if procs else [])]
    summary = {k: summarise(v, names) for k, v in rows.items()}
    write_json(args.name, {"objects": args.objects,
                           "procedural": procs, "before": str(args.before) if args.before else None,
                           "summary": summary, "rows": rows})
    if args.name == "penetration":
        cmd = "python benchmarks/penetration.py" + (" --before <worktree>" if args.before else "")
        write_section("Penetration audit", cmd, section(summary, args, len(objects), procs))
    for k, s in summary.items():
        for e in s:
            print(k, e)


def section(summary: dict[str, list[dict[str, Any]]], args: argparse.Namespace, n_objects: int,
            procs: list[str]) -> str:
    lines = [f"Every grasp the baseline returns (top 5, table at z = 0) on the first {n_objects} held-out objects, "
             f"for {', '.join(args.hands)} and {len(procs)} procedural 3-finger grippers of stream 9 "
             f"({', '.join(procs)}): each posed link's surface ({SAMPLES} samples) against the object mesh by "
             "trimesh's signed distance. 'near': within 1 cm of a contact (the collision test allows 5 mm there, "
             "2 mm elsewhere); 'deep': a sample deeper than 3 mm anywhere. 'other points': grasps touching with "
             "the pads' distal or rolled points.", ""]
    lines += ["| code | hand | points | grasps | deep (> 3 mm) | deep near | deep far | near p90 (mm) | deepest (mm) |",
              "|---|---|---|---:|---:|---:|---:|---:|---:|"]
    for side, rows in summary.items():
        for e in rows:
            lines.append(f"| {side} | {e['hand']} | {e['points']} | {e['grasps']} | {e['deep']} | {e['deep_near']} | "
                         f"{e['deep_far']} | {e['near_p90_mm']:.1f} | {e['deepest_mm']:.1f} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
