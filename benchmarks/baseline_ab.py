"""The baseline's plans (benchmarks/baseline.py) under two checkouts, alternating plan by plan: a code change's
cost and gain measured side by side, in the same minutes of the same machine.

One worker process per checkout imports that checkout's code (``--before``: a ``git worktree`` of the earlier
commit; the other is this one). Each plan runs in the before worker, then in this one, one at a time, so the
two see the same machine load. Prints per hand the success and the median time of both, and writes
results/<name>.json with every row.

Run: ``git worktree add /tmp/before <commit> && python benchmarks/baseline_ab.py --before /tmp/before
[--hands allegro-3f kinova-2f] [--objects 20] [--name baseline_ab]``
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


def _plan(job: tuple[str, str, int]) -> dict[str, Any]:
    from benchmarks.baseline import _plan as plan  # the checkout's own benchmark and code
    from unigrasp.grasp import ik

    row: dict[str, Any] = plan(job)
    row["code"] = str(Path(ik.__file__).resolve().parents[2])
    return row


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--before", type=Path, required=True, help="a checkout of the earlier code (git worktree)")
    ap.add_argument("--hands", nargs="+", required=True)
    ap.add_argument("--objects", type=int, default=20, help="the first held-out objects of benchmarks/baseline.py")
    ap.add_argument("--name", default="baseline_ab")
    args = ap.parse_args()
    from benchmarks.grasp import held_out_objects

    jobs = [(h, o, s) for h in args.hands for o, s in held_out_objects(args.objects)]
    rows: list[dict[str, Any]] = []
    spawn = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(1, spawn, _init, (str(args.before.resolve()),)) as before, \
            ProcessPoolExecutor(1, spawn, _init, (str(ROOT),)) as after:
        before.submit(_plan, jobs[0]).result()  # warm-up, not counted: imports, the hand, the compiled IK's cache
        after.submit(_plan, jobs[0]).result()
        for job in tqdm(jobs, desc="plans, before then after", unit="plan"):
            a = before.submit(_plan, job).result()
            b = after.submit(_plan, job).result()
            rows.append({"hand": job[0], "object": job[1], "scale": job[2], "before": a, "after": b})
    summary = []
    for h in args.hands:
        mine = [r for r in rows if r["hand"] == h]
        entry: dict[str, Any] = {"hand": h, "plans": len(mine)}
        for side in ("before", "after"):
            entry[f"{side}_success"] = float(np.mean([r[side]["found"] > 0 for r in mine]))
            entry[f"{side}_median_s"] = float(np.median([r[side]["total_ms"] for r in mine]) / 1e3)
        entry["median_ratio"] = entry["after_median_s"] / entry["before_median_s"]
        summary.append(entry)
        print(f"{h:16s} {len(mine)} plans: success {entry['before_success']:.0%} -> {entry['after_success']:.0%}, "
              f"median {entry['before_median_s']:.2f} -> {entry['after_median_s']:.2f} s "
              f"(x{entry['median_ratio']:.2f})", flush=True)
    write_json(args.name, {"before": str(args.before), "objects": args.objects, "summary": summary, "rows": rows})


if __name__ == "__main__":
    main()
