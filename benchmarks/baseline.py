"""The analytic baseline on every hand: success and time on held-out objects (issue 9's measure).

Every catalog hand (the 5-finger Shadow with all five fingers, ``shadow``, and with thumb, index and
middle, ``shadow-3f``) plans on the same held-out objects; 3-finger procedural grippers of a stream no
dataset or tuning uses (stream 9) plan on a rotating share of them. One plan is ``plan_baseline`` as the
service runs it for ``method=baseline``: estimated normals, the hand's proposals and the object heuristics,
force closure by quality, then IK and collision in rank order until ``top_k`` (5) grasps are verified or
the budget (the paper's 10 s) is spent, a table at z = 0. Success: at least one verified grasp among the
five returned. Time: the plan's wall time, budget included when it finds fewer than five.

Long: about an hour on one core. Rows are appended to ``--rows`` as they finish and a rerun skips the
ones already there (resume); ``--workers`` plans in parallel processes.

Run: ``python benchmarks/baseline.py [--objects 50] [--procedural 20 --procedural-objects 10] [--workers 1]``
-> results/baseline.json and the section "Baseline per hand" of docs/RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
# The dataset's hand loader first: benchmarks/grasp.py puts this folder on the path, where
# benchmarks/training.py would shadow the training package (the workers fork with it imported).
from training.data.hands import load_dataset_hand  # noqa: I001

from benchmarks.common import ROOT, write_json, write_section
from benchmarks.grasp import TABLE, held_out_objects

from unigrasp.clouds.objects.instances import object_instance
from unigrasp.hands.sources.catalog import catalog
from unigrasp.hands.sources.procedural import gripper_name, sample_spec

TOP_K = 5
TIMEOUT_S = 10.0
HELD_OUT_STREAM = 9  # procedural grippers no dataset config, test or tuning run draws from
TARGET_2F, TARGET_MANY, TARGET_MEDIAN_S = 0.90, 0.85, 2.0


def procedural_3f(count: int, stream: int = HELD_OUT_STREAM) -> list[str]:
    """Names of the first ``count`` 3-finger grippers of ``stream`` (``proc9_00004``)."""
    names: list[str] = []
    seed = 0
    while len(names) < count:
        if sample_spec(seed, stream).n_fingers == 3:
            names.append(gripper_name(seed, stream))
        seed += 1
    return names


def _plan(job: tuple[str, str, int]) -> dict[str, Any]:
    """One (hand, object, scale) plan in a worker process."""
    from unigrasp.grasp.baseline import plan_baseline

    hand_name, obj, scale = job
    hand = load_dataset_hand(hand_name)
    inst = object_instance(obj, scale)
    cloud = inst.cloud()
    res = plan_baseline(hand, cloud.points, None, top_k=TOP_K, support_plane=TABLE, timeout_s=TIMEOUT_S)
    s = res.stats
    return {"hand": hand_name, "fingers": hand.n_fingers, "instance": inst.instance_id, "object": obj,
            "scale": scale, "found": len(res.grasps), "total_ms": res.timing_ms["total"],
            "candidates_ms": res.timing_ms["candidates"], "timed_out": bool(res.timed_out),
            "force_closure": int(s.force_closure), "ik_solved": int(s.ik_solved),
            "collision_free": int(s.collision_free),
            # grasps touching with other points than the pad centres (distal or rolled; the key predates the rolled)
            "distal": sum(int(g.pads is not None and not np.allclose(g.pads, hand.tip_offsets)) for g in res.grasps)}


def _worker_init() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def fits(rows: list[dict[str, Any]]) -> list[bool]:
    """Per plan: does the object fit the hand (its narrowest width, unigrasp.grasp.explain.narrowest_width of the
    same cloud, at most the hand's widest fingertip spread, hand_opening)? An object wider than that has no
    grasp for this hand at all."""
    from unigrasp.grasp.explain import hand_opening, narrowest_width

    width: dict[tuple[str, int], float] = {}
    opening: dict[str, float] = {}
    out = []
    for r in rows:
        key = (str(r["object"]), int(r["scale"]))
        if key not in width:
            width[key] = narrowest_width(object_instance(*key).cloud().points)
        if r["hand"] not in opening:
            opening[str(r["hand"])] = hand_opening(load_dataset_hand(str(r["hand"])))
        out.append(width[key] <= opening[str(r["hand"])])
    return out


def two_finger_possible(opening: float, obj: str, scale: int) -> bool:
    """Is any pair of the plan's cloud points (the same cloud and estimated normals ``plan_baseline`` gets)
    within a hand's ``opening`` (+ the 5 mm contact tolerance) in force closure? If not, no 2-finger grasp
    of this cloud exists under the oracle's friction, whatever the search: the plan's failure is the object's."""
    from unigrasp.clouds.normals import estimate_normals
    from unigrasp.constants import CONTACT_TOL_M
    from unigrasp.grasp.oracle import Cloud
    from unigrasp.grasp.verify import closure_of

    pts = object_instance(obj, scale).cloud().points
    cloud = Cloud(pts, estimate_normals(pts))
    i, j = np.triu_indices(len(pts), 1)
    diff = pts[i] - pts[j]
    near = np.einsum("ij,ij->i", diff, diff) <= (opening + CONTACT_TOL_M) ** 2
    sets = np.stack([i[near], j[near]], axis=1)
    chunk = 500_000
    return any(bool(closure_of(cloud, sets[a:a + chunk])[0].any()) for a in range(0, len(sets), chunk))


def possible(rows: list[dict[str, Any]]) -> list[bool | None]:
    """Per plan: can a grasp exist? True where one was found; for failed 2-finger plans
    :func:`two_finger_possible`; None (not known) for failed plans of more fingers."""
    from unigrasp.grasp.explain import hand_opening

    opening: dict[str, float] = {}
    out: list[bool | None] = []
    for r in rows:
        name = str(r["hand"])
        if int(r["found"]) or int(r["fingers"]) != 2:
            out.append(True if int(r["found"]) else None)
            continue
        if name not in opening:
            opening[name] = hand_opening(load_dataset_hand(name))
        out.append(two_finger_possible(opening[name], str(r["object"]), int(r["scale"])))
    return out


def summarise(rows: list[dict[str, Any]], fit: list[bool] | None = None,
              can: list[bool | None] | None = None) -> list[dict[str, Any]]:
    """Per hand (procedural grippers pooled into one row): objects, success, median and p90 time; with ``fit``
    (per row, :func:`fits`) also the success on the objects that fit the hand."""
    fit = fit if fit is not None else [True] * len(rows)
    can = can if can is not None else [None] * len(rows)
    for r, f, c in zip(rows, fit, can, strict=True):
        r["fits"] = bool(f)
        r["possible"] = c
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        key = "procedural 3-finger (stream 9)" if str(r["hand"]).startswith("proc") else str(r["hand"])
        groups.setdefault(key, []).append(r)
    out = []
    for key, rs in groups.items():
        fingers = int(rs[0]["fingers"])
        found = np.array([int(r["found"]) > 0 for r in rs])
        ms = np.array([float(r["total_ms"]) for r in rs])
        target = TARGET_2F if fingers == 2 else TARGET_MANY
        failed = [r for r in rs if int(r["found"]) == 0]
        why = {"budget spent": sum(bool(r["timed_out"]) for r in failed),
               "no set in force closure": sum(not r["timed_out"] and int(r["force_closure"]) == 0
                                              for r in failed),
               "no IK solution": sum(not r["timed_out"] and int(r["force_closure"]) > 0
                                     and int(r["ik_solved"]) == 0 for r in failed),
               "every solution collides": sum(not r["timed_out"] and int(r["ik_solved"]) > 0
                                              for r in failed)}
        fitting = np.array([bool(r["fits"]) for r in rs])
        distal = [int(r.get("distal", 0)) > 0 for r in rs]
        impossible = sum(r.get("possible") is False for r in rs)
        known = all(r.get("possible") is not None for r in rs)
        out.append({"hand": key, "fingers": fingers, "plans": len(rs),
                    "hands": len({r["hand"] for r in rs}), "success": float(found.mean()),
                    "fitting_plans": int(fitting.sum()),
                    "success_fitting": float(found[fitting].mean()) if fitting.any() else None,
                    "impossible_plans": impossible if known else None,
                    "success_possible": float(found.sum() / (len(rs) - impossible)) if known and len(rs) > impossible
                    else None,
                    "median_s": float(np.median(ms) / 1e3), "p90_s": float(np.percentile(ms, 90) / 1e3),
                    "median_s_found": float(np.median(ms[found]) / 1e3) if found.any() else None,
                    "timed_out": float(np.mean([bool(r["timed_out"]) for r in rs])),
                    "success_target": target, "failures": why,
                    "distal_plans": int(sum(d and f for d, f in zip(distal, found, strict=True))),
                    "meets": bool(found.mean() >= target and np.median(ms) / 1e3 <= TARGET_MEDIAN_S)})
    return sorted(out, key=lambda r: (int(r["fingers"]), str(r["hand"])))


def section(summary: list[dict[str, Any]], n_objects: int, n_proc: int, proc_objects: int,
            before: dict[str, dict[str, Any]] | None = None, before_name: str = "") -> str:
    lines = [f"The analytic baseline (`method=baseline`: estimated normals, the hand's own sets -- proposals and, "
             "for 3 to 5 fingers, closing sweeps -- and the object heuristics, for 4 and 5 fingers more sweeps while "
             "they find grasps, then uniformly drawn sets, checked after the hand's; force closure by quality, IK "
             "and collision in rank order) asked for "
             f"the top {TOP_K} "
             f"grasps within the paper's {TIMEOUT_S:.0f} s, table at z = 0, on {n_objects} held-out objects (test "
             f"split, one seeded scale each, fused 8-view clouds). {n_proc} procedural 3-finger grippers of "
             f"stream {HELD_OUT_STREAM} (never used for data or tuning) plan on {proc_objects} of the objects each, "
             "in rotation. Success: at least one verified grasp returned (every returned grasp passed IK, "
             f"collision and force closure). Targets: success >= {TARGET_2F:.0%} for 2 fingers, >= "
             f"{TARGET_MANY:.0%} for 3 or more, median time <= {TARGET_MEDIAN_S:.0f} s. Time includes the budget "
             "spent when fewer than five are found; 'median when found' only counts plans that found one. Failed "
             "plans by cause: the budget ran out (t), candidates ran out with none in force closure (fc), with "
             "none solved by IK (ik), or with every IK solution colliding (col). 'Objects that fit': plans whose "
             "object's narrowest width is at most the hand's widest fingertip spread (the others are too wide "
             "for this hand as a whole, though a handle or a rim may still fit); the targets are on all plans. "
             "'No grasp exists' (2 fingers): failed plans where no pair of the cloud's points within the hand's "
             "opening (+ 5 mm) is in force closure, checked over every pair, so no 2-finger grasp of that cloud "
             "exists under the oracle's friction; 'success where one can' leaves them out. "
             "'Other pad points': successful plans with a grasp that touches with other points than the pad "
             "centres: the pads' distal points (the pad centres would enter the table) or, on round tips and "
             "pads' end edges, the rolled ones (the pad normal turned towards the fingertip's end)."
             + (f" 'Before': success and median of {before_name} on the same plans." if before else ""), "",
             "| hand | fingers | plans | success | target | objects that fit: plans, success | no grasp exists: "
             "plans, success where one can | median (s) | p90 (s) "
             "| median when found (s) | budget spent | failed: t / fc / ik / col | other pad points | meets both |"
             + (" before: success, median (s) |" if before else ""),
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|" + ("---:|" if before else "")]
    for r in summary:
        mf = "-" if r["median_s_found"] is None else f"{r['median_s_found']:.2f}"
        sf = "-" if r["success_fitting"] is None else f"{r['success_fitting']:.0%}"
        imp = r.get("impossible_plans")
        sp = r.get("success_possible")
        ip = "-" if imp is None else f"{imp}, {'-' if sp is None else f'{sp:.0%}'}"
        line = (f"| {r['hand']} | {r['fingers']} | {r['plans']} | {r['success']:.0%} | "
                f"{r['success_target']:.0%} | {r['fitting_plans']}, {sf} | {ip} | {r['median_s']:.2f} | "
                f"{r['p90_s']:.2f} | {mf} | "
                f"{r['timed_out']:.0%} | {' / '.join(str(v) for v in r['failures'].values())} | "
                f"{r.get('distal_plans', 0)} | {'yes' if r['meets'] else 'no'} |")
        if before:
            b = before.get(str(r["hand"]))
            line += " - |" if b is None else f" {b['success']:.0%}, {b['median_s']:.2f} |"
        lines.append(line)
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--objects", type=int, default=50)
    ap.add_argument("--procedural", type=int, default=20)
    ap.add_argument("--procedural-objects", type=int, default=10)
    ap.add_argument("--hands", nargs="*", default=None, help="catalog hands (default: the whole catalog)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--rows", type=Path, default=ROOT / "runs" / "bench" / "baseline_rows.jsonl")
    ap.add_argument("--before", type=Path, default=None,
                    help="an earlier results/baseline.json: its per-hand success and median go beside")
    ap.add_argument("--before-name", default="the earlier run", help="what to call it in the table's note")
    args = ap.parse_args()

    objects = held_out_objects(args.objects)
    hands = args.hands if args.hands is not None else list(catalog())
    jobs = [(h, o, s) for h in hands for o, s in objects]
    for i, name in enumerate(procedural_3f(args.procedural)):
        for j in range(args.procedural_objects):
            o, s = objects[(i * args.procedural_objects + j) % len(objects)]
            jobs.append((name, o, s))
    args.rows.parent.mkdir(parents=True, exist_ok=True)
    done: dict[tuple[str, str, int], dict[str, Any]] = {}
    if args.rows.exists():
        for line in args.rows.read_text().splitlines():
            r = json.loads(line)
            done[(r["hand"], r["object"], int(r["scale"]))] = r
    todo = [j for j in jobs if j not in done]
    print(f"{len(jobs)} plans, {len(jobs) - len(todo)} already in {args.rows}", flush=True)
    with args.rows.open("a") as f, ProcessPoolExecutor(args.workers, initializer=_worker_init) as pool:
        for r in tqdm(pool.map(_plan, todo), total=len(todo), desc="baseline", unit="plan"):
            f.write(json.dumps(r) + "\n")
            f.flush()
            done[(str(r["hand"]), str(r["object"]), int(r["scale"]))] = r
    rows = [done[j] for j in jobs]
    summary = summarise(rows, fits(rows), possible(rows))
    for r in summary:
        print(f"{r['hand']:32s} {r['success']:.0%} median {r['median_s']:.2f} s", flush=True)
    write_json("baseline", {"top_k": TOP_K, "timeout_s": TIMEOUT_S, "objects": len(objects),
                            "procedural_stream": HELD_OUT_STREAM, "summary": summary, "rows": rows})
    before = None
    if args.before is not None:
        before = {str(b["hand"]): b for b in json.loads(args.before.read_text())["summary"]}
    command = "python benchmarks/baseline.py" + (f" --before {args.before}" if args.before else "")
    write_section("Baseline per hand", command,
                  section(summary, len(objects), args.procedural, args.procedural_objects, before, args.before_name))


if __name__ == "__main__":
    main()
