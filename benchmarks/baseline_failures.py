"""Why the baseline's failed plans failed (issue 9): the stages of each failed plan of results/baseline.json.

For every plan in results/baseline.json that found no grasp (by default the procedural 3-finger grippers'),
the plan's first ranking is made again as ``plan_baseline`` makes it, and its first ``--sets`` sets that pass
the table-clearance test go through the oracle's IK (``solve_ik`` as ``validate`` calls it). Reported per plan:

- IK solved, and of those the solutions that reach into the table and into the object (the oracle's
  collision test, split in its two parts);
- for the unsolved sets, the IK's best attempt: its worst fingertip's distance to its contact and its worst
  pad-normal angle to the inward surface normal (the oracle allows 5 mm and NORMAL_TOL_DEG);
- the closing sweeps' own sets (the hand closed on the cloud: each finger touches with its pad facing the
  surface within the sweep's looser PAD_COS) in force closure, and how many the IK solves and how many are
  valid if the pad-normal tolerance were 30 (the oracle's), 45 or 60 degrees. The looser ones are a what-if,
  not the oracle: they say whether the pads' orientation is what stops these hands.

Also the success of every procedural gripper's plans by its family (revolute: curling fingers; parallel:
sliding jaws) and pad shape. Run after benchmarks/baseline.py:
``python benchmarks/baseline_failures.py [--sets 512] [--hands proc]`` -> results/baseline_failures.json and
the section "Baseline failures" of docs/RESULTS.md. About 5 minutes on one core for the 56 failed plans.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from training.data.hands import load_dataset_hand, procedural_id  # noqa: I001  (before benchmarks.*: see benchmarks/baseline.py)

from benchmarks.common import RESULTS, write_json, write_section
from benchmarks.grasp import TABLE

from unigrasp.clouds.normals import estimate_normals
from unigrasp.clouds.objects.instances import object_instance
from unigrasp.constants import NORMAL_TOL_DEG
from unigrasp.grasp import ik
from unigrasp.grasp.baseline import FIRST_HEURISTICS, MAX_CANDIDATES, rank_baseline
from unigrasp.grasp.clearance import clears_support
from unigrasp.grasp.closing import closing_sets
from unigrasp.grasp.collision import below_plane, hand_collides
from unigrasp.grasp.oracle import Cloud, validate
from unigrasp.grasp.verify import closure_of
from unigrasp.hands.sources.procedural import sample_spec

WHAT_IF_DEG = (NORMAL_TOL_DEG, 45.0, 60.0)
SWEEP_SETS = 128  # of the sweep's sets in force closure, checked per tolerance


@contextlib.contextmanager
def normal_tolerance(deg: float) -> Iterator[None]:
    """The IK's pad-normal success tolerance set to ``deg`` for the block (a what-if; the oracle's is restored)."""
    old = ik.NORMAL_TOL_DEG
    ik.NORMAL_TOL_DEG = deg
    try:
        yield
    finally:
        ik.NORMAL_TOL_DEG = old


def diagnose(hand_name: str, obj: str, scale: int, n_sets: int) -> dict[str, Any]:
    """The stages of one failed plan (module docstring)."""
    hand = load_dataset_hand(hand_name)
    pts = object_instance(obj, scale).cloud().points
    cloud = Cloud(pts, estimate_normals(pts))
    k = hand.n_fingers
    first = rank_baseline(hand, cloud, max_candidates=FIRST_HEURISTICS if k == 3 else MAX_CANDIDATES,
                          support_plane=TABLE, heuristics=k <= 3)  # the first ranking, as plan_baseline makes it
    sets = first.sets[:n_sets]
    sets = sets[clears_support(hand, cloud.points, cloud.normals, sets, TABLE)]
    out: dict[str, Any] = {"hand": hand_name, "object": obj, "scale": scale, "height_m": float(np.ptp(pts[:, 2])),
                           "ranked": len(first.sets), "checked": len(sets)}
    c, m = cloud.points[sets], cloud.normals[sets]
    res = ik.solve_ik(hand, c, m, prefer=np.repeat(-TABLE[0][None], len(sets), 0), support_plane=TABLE)
    ok = np.flatnonzero(res.success)
    miss = np.flatnonzero(~res.success)
    out["ik_solved"] = len(ok)
    out["miss_pos_mm"] = float(np.median(res.pos_err[miss].max(1)) * 1e3) if len(miss) else None
    out["miss_angle_deg"] = float(np.median(res.ang_err[miss].max(1))) if len(miss) else None
    if len(ok):
        contacts = np.take_along_axis(c[ok], res.assignment[ok][..., None], axis=1)
        table = below_plane(hand, res.R[ok], res.t[ok], res.x[ok], TABLE)
        obj_hit = hand_collides(hand, res.R[ok], res.t[ok], res.x[ok], pts, None, contacts=contacts)
        out.update(into_table=int(table.sum()), into_object=int(obj_hit.sum()), free=int((~table & ~obj_hit).sum()))
    else:
        out.update(into_table=0, into_object=0, free=0)
    swept = closing_sets(hand, cloud.points, cloud.normals, support_plane=TABLE)
    fc, _ = closure_of(cloud, swept)
    swept = swept[fc][:SWEEP_SETS]
    out["sweep_sets"] = len(swept)
    for deg in WHAT_IF_DEG:
        with normal_tolerance(deg):
            v = validate(hand, cloud, swept, support_plane=TABLE) if len(swept) else None
        out[f"sweep_ik_{deg:g}"] = 0 if v is None else int(v.ik_success.sum())
        out[f"sweep_valid_{deg:g}"] = 0 if v is None else int(v.valid.sum())
    return out


def by_kind(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Success of the procedural grippers' plans by family and by pad shape."""
    groups: dict[str, list[bool]] = defaultdict(list)
    for r in rows:
        procedural = procedural_id(str(r["hand"]))
        if procedural is None:  # a catalog hand
            continue
        spec = sample_spec(*procedural)
        for key in (f"family {spec.family}", f"pads {spec.pad_shape}"):
            groups[key].append(int(r["found"]) > 0)
    return [{"kind": key, "plans": len(v), "success": float(np.mean(v))} for key, v in sorted(groups.items())]


def section(diag: list[dict[str, Any]], kinds: list[dict[str, Any]], source: dict[str, Any]) -> str:
    tol = [f"{d:g}" for d in WHAT_IF_DEG]
    lines = [
        f"The failed plans of results/baseline.json ({len(diag)} of the hands asked for), each plan's first "
        "ranking made again and its first sets that pass the table-clearance test given to the oracle's IK: "
        "how many it solves, and of those how many reach into the table or the object (the two parts of the "
        "collision test); for the unsolved sets, the median over them of the IK's best attempt (worst "
        f"fingertip's distance to its contact, worst pad-normal angle; the oracle allows 5 mm and "
        f"{NORMAL_TOL_DEG:g} degrees). Then the closing sweeps' own sets in force closure (the hand closed on "
        "the cloud, its pads facing the surface within the sweep's looser PAD_COS): IK solved and valid with "
        "the pad-normal tolerance at " + ", ".join(tol) + " degrees (the first is the oracle's; the others are "
        f"a what-if, not the oracle). Baseline run: {source.get('date', '?')}.",
        "",
        "| plan | object height (cm) | first ranking | checked | IK solved | into the table | into the object | free "
        "| unsolved: tip (mm), pad angle (deg) | sweep sets | "
        + " | ".join(f"sweep IK / valid at {t}" for t in tol) + " |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---|---:|" + "---|" * len(tol),
    ]
    for d in diag:
        miss = ("-" if d["miss_pos_mm"] is None else f"{d['miss_pos_mm']:.1f}, {d['miss_angle_deg']:.0f}")
        what_if = " | ".join(f"{d[f'sweep_ik_{t}']} / {d[f'sweep_valid_{t}']}" for t in tol)
        lines.append(f"| {d['hand']} {d['object']}@{d['scale']} | {d['height_m'] * 100:.1f} | {d['ranked']} | "
                     f"{d['checked']} | {d['ik_solved']} | {d['into_table']} | {d['into_object']} | {d['free']} | "
                     f"{miss} | {d['sweep_sets']} | {what_if} |")
    n = len(diag)
    none = sum(d["ik_solved"] == 0 for d in diag)
    angle = [d["miss_angle_deg"] for d in diag if d["miss_angle_deg"] is not None]
    pos = [d["miss_pos_mm"] for d in diag if d["miss_pos_mm"] is not None]
    lines += ["", f"Totals: {none} of {n} plans have no IK solution among the sets checked; the others "
              f"{sum(d['ik_solved'] for d in diag)} solutions, {sum(d['into_table'] for d in diag)} into the table, "
              f"{sum(d['into_object'] for d in diag)} into the object, {sum(d['free'] for d in diag)} free. "
              f"Unsolved sets, median over plans: tip {np.median(pos):.1f} mm, pad angle {np.median(angle):.0f} "
              "degrees. Sweep sets valid at " + ", ".join(f"{t}: {sum(d[f'sweep_valid_{t}'] for d in diag)} "
                                      f"(in {sum(d[f'sweep_valid_{t}'] > 0 for d in diag)} plans)" for t in tol) + ".",
              "", "Success of the procedural grippers' plans (all of them, results/baseline.json) by kind:", "",
              "| kind | plans | success |", "|---|---:|---:|"]
    lines += [f"| {r['kind']} | {r['plans']} | {r['success']:.0%} |" for r in kinds]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sets", type=int, default=512, help="of each failed plan's first ranking, checked")
    ap.add_argument("--hands", default="proc", help="hands whose name starts with this (default: procedural)")
    args = ap.parse_args()
    source = json.loads((RESULTS / "baseline.json").read_text())
    rows = source["rows"]
    failed = [r for r in rows if str(r["hand"]).startswith(args.hands) and not int(r["found"])]
    diag = [diagnose(str(r["hand"]), str(r["object"]), int(r["scale"]), args.sets)
            for r in tqdm(failed, desc="failed plans", unit="plan")]
    kinds = by_kind(rows)
    write_json("baseline_failures", {"sets": args.sets, "what_if_deg": list(WHAT_IF_DEG), "plans": diag,
                                     "kinds": kinds})
    command = "python benchmarks/baseline_failures.py" + (f" --sets {args.sets}" if args.sets != 512 else "") + (
        f" --hands {args.hands}" if args.hands != "proc" else "")
    write_section("Baseline failures", command, section(diag, kinds, source))


if __name__ == "__main__":
    main()
