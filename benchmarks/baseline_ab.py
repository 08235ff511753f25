"""The baseline's plans (benchmarks/baseline.py) under two checkouts, alternating plan by plan: a code change's
cost and gain measured side by side, in the same minutes of the same machine.

One worker process per checkout imports that checkout's code (``--before``: a ``git worktree`` of the earlier
commit; the other is this one). Each plan runs in the before worker, then in this one, one at a time, so the
two see the same machine load. Prints per hand the success and the median time of both, and writes
results/<name>.json with every row.

``--service`` plans on the service benchmark's clouds instead (benchmarks/service.py: the first held-out objects
at their 10 cm scale, with their normals, each sent twice), with its top 10 and 5 s budget unless ``--top-k`` and
``--timeout-s`` say otherwise: the in-process cost of a change to what the service's baseline verifies.

Run: ``git worktree add /tmp/before <commit> && python benchmarks/baseline_ab.py --before /tmp/before
[--hands allegro-3f kinova-2f] [--objects 20] [--service] [--name baseline_ab]``
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ROOT, write_json


def _init(root: str) -> None:
    """A worker (spawned, not forked: nothing of this checkout's code is imported yet, but this module's own
    imports) that imports the code of the checkout at ``root``."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    for name in [m for m in sys.modules if m.split(".")[0] in ("benchmarks", "unigrasp", "training")]:
        del sys.modules[name]
    sys.path.insert(0, root)


def code_root() -> str:
    """The checkout whose code this worker imported (to tell the two sides' rows apart)."""
    from unigrasp.grasp import ik

    return str(Path(ik.__file__).resolve().parents[2])


def _plan(job: tuple[str, str, int]) -> dict[str, Any]:
    from benchmarks.baseline import _plan as plan  # the checkout's own benchmark and code

    row: dict[str, Any] = plan(job)
    row["code"] = code_root()
    return row


def _plan_cloud(job: tuple[str, str, np.ndarray, np.ndarray, int, float]) -> dict[str, Any]:
    """One plan on a given cloud with normals (the service benchmark's form), with the checkout's code."""
    from training.data.hands import load_dataset_hand  # noqa: I001 (before benchmarks.grasp, which shadows it)
    from benchmarks.grasp import TABLE
    from unigrasp.grasp.baseline import plan_baseline

    hand_name, instance, points, normals, top_k, timeout_s = job
    res = plan_baseline(load_dataset_hand(hand_name), points, normals, top_k=top_k, support_plane=TABLE,
                        timeout_s=timeout_s)
    return {"hand": hand_name, "instance": instance, "found": len(res.grasps), "all_found": len(res.grasps) >= top_k,
            "total_ms": res.timing_ms["total"], "ik_ms": res.timing_ms["ik"],
            "candidates_ms": res.timing_ms["candidates"], "code": code_root()}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--before", type=Path, required=True, help="a checkout of the earlier code (git worktree)")
    ap.add_argument("--hands", nargs="+", required=True)
    ap.add_argument("--objects", type=int, default=20, help="the first held-out objects of benchmarks/baseline.py")
    ap.add_argument("--service", action="store_true", help="the service benchmark's clouds, top 10, 5 s")
    ap.add_argument("--top-k", type=int, default=None, help="with --service (default 10)")
    ap.add_argument("--timeout-s", type=float, default=None, help="with --service (default 5)")
    ap.add_argument("--name", default="baseline_ab")
    args = ap.parse_args()
    from benchmarks.common import held_out_clouds
    from benchmarks.grasp import held_out_objects

    plan: Any = _plan
    jobs: list[Any] = [(h, o, s) for h in args.hands for o, s in held_out_objects(args.objects)]
    if args.service:
        plan, top_k, timeout_s = _plan_cloud, args.top_k or 10, args.timeout_s or 5.0
        clouds = held_out_clouds(args.objects)
        jobs = [(h, i, p, n, top_k, timeout_s) for h in args.hands for i, p, n in clouds * 2]
    rows: list[dict[str, Any]] = []
    spawn = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(1, spawn, _init, (str(args.before.resolve()),)) as before, \
            ProcessPoolExecutor(1, spawn, _init, (str(ROOT),)) as after:
        before.submit(plan, jobs[0]).result()  # warm-up, not counted: imports, the hand, the compiled IK's cache
        after.submit(plan, jobs[0]).result()
        for job in tqdm(jobs, desc="plans, before then after", unit="plan"):
            a = before.submit(plan, job).result()
            b = after.submit(plan, job).result()
            rows.append({"hand": job[0], "object": job[1], **({} if args.service else {"scale": job[2]}),
                         "before": a, "after": b})
    summary = []
    for h in args.hands:
        mine = [r for r in rows if r["hand"] == h]
        entry: dict[str, Any] = {"hand": h, "plans": len(mine)}
        for side in ("before", "after"):
            entry[f"{side}_success"] = float(np.mean([r[side]["found"] > 0 for r in mine]))
            entry[f"{side}_median_s"] = float(np.median([r[side]["total_ms"] for r in mine]) / 1e3)
            if args.service:
                entry[f"{side}_all_found"] = float(np.mean([r[side]["all_found"] for r in mine]))
                entry[f"{side}_ik_median_s"] = float(np.median([r[side]["ik_ms"] for r in mine]) / 1e3)
        entry["median_ratio"] = entry["after_median_s"] / entry["before_median_s"]
        summary.append(entry)
        extra = (f", all found {entry['before_all_found']:.0%} -> {entry['after_all_found']:.0%}, IK median "
                 f"{entry['before_ik_median_s']:.2f} -> {entry['after_ik_median_s']:.2f} s" if args.service else "")
        print(f"{h:16s} {len(mine)} plans: success {entry['before_success']:.0%} -> {entry['after_success']:.0%}, "
              f"median {entry['before_median_s']:.2f} -> {entry['after_median_s']:.2f} s "
              f"(x{entry['median_ratio']:.2f}){extra}", flush=True)
    write_json(args.name, {"before": str(args.before), "objects": args.objects, "service": args.service,
                           "summary": summary, "rows": rows})


if __name__ == "__main__":
    main()
