"""Hand-driven proposals: time and yield of ``propose`` per catalog hand, and the analytic baseline with and
without them (success = at least one oracle-valid grasp in the top 5, within the paper's 10 s).

Run: ``python benchmarks/proposals.py [--objects 8] [--baseline-objects 8] [--hands robotiq-3f,...]
[--before COMMIT]`` -> results/proposals.json and the sections "Proposals" and "Baseline with proposals" of
docs/RESULTS.md (``--baseline-objects 0`` leaves the baseline's JSON rows and section as they are).
``--before`` also times ``propose`` as it was at COMMIT (read with ``git show``), in this process, alternating
with today's object by object, and checks that the two give the same sets.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import RESULTS, ROOT, write_json, write_section

from unigrasp.clouds.normals import estimate_normals
from unigrasp.clouds.objects.instances import object_instance
from unigrasp.clouds.objects.split import load_split
from unigrasp.grasp.baseline import TIMEOUT_S, rank_baseline
from unigrasp.grasp.oracle import Cloud
from unigrasp.grasp.proposals import CONFIGS, SEARCH_POINTS, propose
from unigrasp.grasp.verify import verify_ranked
from unigrasp.hands.sources.catalog import catalog, load_catalog_hand

TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)
BASELINE_HANDS = ("robotiq-3f", "jaco-3f", "allegro-3f", "panda-hand")
TOP_K = 5


def held_out_clouds(n: int, seed: int = 0) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """n held-out (test split) objects, one seeded scale each: (instance id, points, estimated normals)."""
    ids = load_split("test")
    rng = np.random.default_rng(seed)
    out = []
    for i in rng.permutation(len(ids)):
        scale = int(rng.integers(0, 5))
        try:
            inst = object_instance(ids[i], scale)
        except ValueError:
            continue  # a skipped (broken) object
        pts = inst.cloud().points
        out.append((inst.instance_id, pts, estimate_normals(pts)))
        if len(out) == n:
            break
    return out


def old_propose(commit: str):  # type: ignore[no-untyped-def]
    """``propose`` of unigrasp/grasp/proposals.py at ``commit`` (imports of the hands' old module paths mapped)."""
    text = subprocess.run(["git", "show", f"{commit}:unigrasp/grasp/proposals.py"], cwd=ROOT, check=True,
                          capture_output=True, text=True).stdout
    text = text.replace("unigrasp.hands.hand import", "unigrasp.hands.model.hand import")
    path = RESULTS / f".proposals_{commit}.py"
    path.write_text(text)
    try:
        spec = importlib.util.spec_from_file_location(f"proposals_{commit}", path)
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
    finally:
        path.unlink()
    return mod.propose


def bench_propose(clouds: list[tuple[str, np.ndarray, np.ndarray]], before: str | None) -> list[dict[str, object]]:
    """propose per catalog hand on each cloud; with ``before``, that commit's propose too, the two alternating
    object by object in this process (which goes first alternating too), and whether they gave the same sets."""
    rows = []
    old = old_propose(before) if before else None
    for name in catalog():
        hand = load_catalog_hand(name)
        propose(hand, clouds[0][1], clouds[0][2])  # the hand's shapes are computed once and cached
        if old is not None:
            old(hand, clouds[0][1], clouds[0][2])  # and the old module's own cache
        ms, n, ms_old, same = [], [], [], []
        for i, (_iid, pts, nrm) in enumerate(clouds):
            sides = {"now": propose} if old is None else {"now": propose, "before": old}
            out = {}
            for side in sides if i % 2 == 0 else reversed(list(sides)):
                t = time.perf_counter()
                out[side] = sides[side](hand, pts, nrm)
                (ms if side == "now" else ms_old).append((time.perf_counter() - t) * 1e3)
            n.append(len(out["now"]))
            if old is not None:
                same.append(bool(np.array_equal(out["now"], out["before"])))
        rows.append({"hand": name, "fingers": hand.n_fingers, "dof": hand.dof, "objects": len(clouds),
                     "median_ms": float(np.median(ms)), "max_ms": float(np.max(ms)),
                     "median_sets": float(np.median(n)), "min_sets": int(np.min(n))})
        if old is not None:
            rows[-1].update(before=before, before_median_ms=float(np.median(ms_old)),
                            paired_ratio_median=float(np.median(np.array(ms) / np.array(ms_old))),
                            same_sets=float(np.mean(same)))
        print(f"propose {name:16s} k={hand.n_fingers} median {np.median(ms):6.0f} ms (max {np.max(ms):.0f}), "
              f"sets median {np.median(n):.0f} (min {np.min(n)})"
              + (f", before {np.median(ms_old):.0f} ms, same sets {np.mean(same):.0%}" if old is not None else ""),
              flush=True)
    return rows


def plan_top5(hand, pts: np.ndarray, nrm: np.ndarray, proposals: bool) -> tuple[int, float, int]:
    """(valid grasps found, up to 5; total ms; sets the oracle checked), as plan_baseline with top_k = 5."""
    t0 = time.perf_counter()
    cloud = Cloud(pts, nrm)
    ranking = rank_baseline(hand, cloud, seed=0, proposals=proposals)
    done = verify_ranked(hand, cloud, ranking.sets, ranking.scores, top_k=TOP_K, deadline=t0 + TIMEOUT_S,
                         support_plane=TABLE, seed=0, closure=(ranking.fc, ranking.quality))
    return len(done.grasps), (time.perf_counter() - t0) * 1e3, done.evaluated


def bench_baseline(hands: list[str], clouds: list[tuple[str, np.ndarray, np.ndarray]]) -> list[dict[str, object]]:
    rows = []
    for name in hands:
        hand = load_catalog_hand(name)
        plan_top5(hand, clouds[0][1][:512], clouds[0][2][:512], True)  # warm-up: compiled IK, cached shapes
        for with_prop in (False, True):
            found, ms, checked, errors = [], [], [], []
            for iid, pts, nrm in clouds:
                t0 = time.perf_counter()
                try:
                    f, t, c = plan_top5(hand, pts, nrm, with_prop)
                except np.linalg.LinAlgError as e:  # force closure's hull quality on a degenerate basis
                    f, t, c = 0, (time.perf_counter() - t0) * 1e3, 0
                    errors.append(f"{iid}: {e}")
                found.append(f)
                ms.append(t)
                checked.append(c)
            rows.append({"hand": name, "fingers": hand.n_fingers, "proposals": with_prop, "objects": len(clouds),
                         "success": float(np.mean(np.array(found) > 0)), "full_top5": float(np.mean(np.array(found)
                                                                                              == TOP_K)),
                         "median_ms": float(np.median(ms)), "p90_ms": float(np.percentile(ms, 90)),
                         "median_checked": float(np.median(checked)), "errors": errors})
            r = rows[-1]
            print(f"baseline {name:12s} proposals={with_prop!s:5s} success {r['success']:.2f} (5 of 5: "
                  f"{r['full_top5']:.2f}), median {r['median_ms']:.0f} ms, p90 {r['p90_ms']:.0f} ms, errors {errors}",
                  flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--objects", type=int, default=8, help="held-out objects for the propose timing")
    ap.add_argument("--baseline-objects", type=int, default=8, help="held-out objects for the baseline (0: skip)")
    ap.add_argument("--hands", default=",".join(BASELINE_HANDS), help="baseline hands, comma separated")
    ap.add_argument("--before", default=None, help="also time propose as it was at this commit")
    args = ap.parse_args()
    clouds = held_out_clouds(max(args.objects, args.baseline_objects))
    prop_rows = bench_propose(clouds[: args.objects], args.before)
    base_rows = bench_baseline(args.hands.split(","), clouds[: args.baseline_objects]) if args.baseline_objects else []
    last = RESULTS / "proposals.json"
    kept = json.loads(last.read_text()).get("baseline", []) if last.is_file() and not base_rows else base_rows
    write_json("proposals", {"search_points": SEARCH_POINTS, "configs": CONFIGS, "propose": prop_rows,
                             "baseline": kept, "top_k": TOP_K, "timeout_s": TIMEOUT_S})
    cmd = (f"python benchmarks/proposals.py --objects {args.objects} --baseline-objects {args.baseline_objects}"
           + (f" --hands {args.hands}" if args.hands != ",".join(BASELINE_HANDS) else "")
           + (f" --before {args.before}" if args.before else ""))
    lines = [f"`unigrasp.grasp.proposals.propose` per catalog hand on {args.objects} held-out objects (fused "
             f"clouds, 2048 points, PCA normals): {SEARCH_POINTS} search points, {CONFIGS} shapes chosen by "
             "coverage, at most 2000 sets. The hand's shapes are computed once per hand (cached) and not timed."
             + (f" 'Before': `propose` of commit {args.before}, in the same process, the two alternating object "
                "by object; 'same sets': the share of objects on which both returned the same sets, in the same "
                "order." if args.before else ""),
             "", "| hand | fingers | DoF | median ms | max ms | sets (median) | sets (min) | before: median ms | "
             "paired now/before, median | same sets |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    lines += [f"| {r['hand']} | {r['fingers']} | {r['dof']} | {r['median_ms']:.0f} | {r['max_ms']:.0f} | "
              f"{r['median_sets']:.0f} | {r['min_sets']} | "
              + (f"{r['before_median_ms']:.0f} | {r['paired_ratio_median']:.2f} | {100 * r['same_sets']:.0f} % |"
                 if "before_median_ms" in r else "- | - | - |") for r in prop_rows]
    write_section("Proposals", cmd, "\n".join(lines))
    if base_rows:
        lines = [f"Analytic baseline on {args.baseline_objects} held-out objects (test split, one seeded scale each; "
                 f"fused clouds, PCA normals, table at z = 0), top {TOP_K}, {TIMEOUT_S:.0f} s budget: heuristics "
                 "only (before) against heuristics + the hand's proposals, interleaved (after). Success: at least "
                 "one oracle-valid grasp returned; time: the whole call (it stops at 5 valid grasps or the "
                 "budget). An object whose ranking raised (force closure's hull quality: singular basis) counts as "
                 "a failure; the errors column names them.", "",
                 "| hand | fingers | candidates | success | 5 of 5 found | median ms | p90 ms | sets checked "
                 "(median) | errors |", "|---|---:|---|---:|---:|---:|---:|---:|---|"]
        lines += [f"| {r['hand']} | {r['fingers']} | {'heuristics + proposals' if r['proposals'] else 'heuristics'}"
                  f" | {r['success']:.2f} | {r['full_top5']:.2f} | {r['median_ms']:.0f} | {r['p90_ms']:.0f} | "
                  f"{r['median_checked']:.0f} | {'; '.join(r['errors']) or '-'} |" for r in base_rows]
        write_section("Baseline with proposals", cmd, "\n".join(lines))


if __name__ == "__main__":
    main()
