"""Grasp analysis: batched IK per catalog hand against a pinocchio per-candidate loop, the oracle's
time per candidate, and the analytic baseline on 50 held-out objects for a 2- and a 3-finger hand.
(Force-closure throughput has its own benchmark, benchmarks/force_closure.py.)

Run: ``python benchmarks/grasp.py [--objects 50]`` -> results/grasp.json and a section of docs/RESULTS.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import time_call, write_json, write_section

from unigrasp.clouds.objects.instances import object_instance
from unigrasp.clouds.objects.split import load_split
from unigrasp.constants import CONTACT_TOL_M, NORMAL_TOL_DEG
from unigrasp.grasp.baseline import plan_baseline
from unigrasp.grasp.ik import W_N, _exp_so3, _skew, seed_poses, solve_ik
from unigrasp.grasp.oracle import Cloud, validate
from unigrasp.hands.catalog import catalog, load_catalog_hand
from unigrasp.hands.hand import Hand

B_IK = 256
IK_TARGET_MS = 50.0  # DESIGN section 9, 3 fingers
TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)


def reachable_targets(hand: Hand, B: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Contacts made by FK of random configurations and root poses (the tests' definition of reachable)."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(hand.lower, hand.upper, (B, hand.dof))
    p, n = hand.tip_frames(x)
    R = _exp_so3(rng.normal(size=(B, 3)) * 2)
    t = rng.normal(size=(B, 3)) * 0.1
    return np.einsum("bij,bkj->bki", R, p) + t[:, None], -np.einsum("bij,bkj->bki", R, n)


def pinocchio_dls(hand: Hand, c: np.ndarray, m: np.ndarray, iterations: int = 40, damp: float = 1e-4) -> np.ndarray:
    """The same residual (tip positions + W_N * normals) solved one candidate at a time with pinocchio's
    kinematics, damped least squares, the finger assignment given, the same Kabsch seed. Returns success."""
    model, frames = hand.tree.pin_model_with_points(hand.tip_links, hand.tip_offsets)
    data = model.createData()
    root_inv = np.linalg.inv(hand.tree.pin_root)
    cols = [model.joints[model.getJointId(n)].idx_v for n in hand.tree.joint_names]
    R0, t0 = seed_poses(hand, c, hand.central[None])
    ok = np.zeros(len(c), dtype=bool)
    for b in range(len(c)):
        R, t, x = R0[b, 0].copy(), t0[b, 0].copy(), hand.central.copy()
        for _ in range(iterations):
            q = hand.tree.pin_q(x)
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            rows, res = [], []
            for k, fid in enumerate(frames):
                oMf = root_inv @ data.oMf[fid].homogeneous
                Jf = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
                Jv = (root_inv[:3, :3] @ Jf[:3])[:, cols] @ hand.tree.A
                Jw = (root_inv[:3, :3] @ Jf[3:])[:, cols] @ hand.tree.A
                pw = R @ oMf[:3, 3] + t
                nw = R @ oMf[:3, :3] @ hand.tip_normals[k]
                res += [pw - c[b, k], W_N * (nw + m[b, k])]
                rows += [np.hstack([np.eye(3), -_skew(pw), R @ Jv]),
                         np.hstack([np.zeros((3, 3)), -W_N * _skew(nw), -W_N * _skew(nw) @ R @ Jw])]
            J, r = np.vstack(rows), np.concatenate(res)
            step = -np.linalg.solve(J.T @ J + damp * np.eye(J.shape[1]), J.T @ r)
            Rot = _exp_so3(step[3:6])
            R, t, x = Rot @ R, Rot @ t + step[:3], hand.clip(x + step[6:])
        q = hand.tree.pin_q(x)
        pin.framesForwardKinematics(model, data, q)
        err, ang = [], []
        for k, fid in enumerate(frames):
            oMf = root_inv @ data.oMf[fid].homogeneous
            err.append(np.linalg.norm(R @ oMf[:3, 3] + t - c[b, k]))
            ang.append(np.degrees(np.arccos(np.clip(-(R @ oMf[:3, :3] @ hand.tip_normals[k]) @ m[b, k], -1, 1))))
        ok[b] = max(err) < CONTACT_TOL_M and max(ang) < NORMAL_TOL_DEG
    return ok


def bench_ik() -> list[dict[str, object]]:
    rows = []
    for name in catalog():
        hand = load_catalog_hand(name)
        c, m = reachable_targets(hand, B_IK)
        res = solve_ik(hand, c, m)
        t = time_call(lambda hand=hand, c=c, m=m: solve_ik(hand, c, m), repeat=5, warmup=1)
        n_pin = 32  # the loop is slow; time a slice and scale
        t0 = time.perf_counter()
        ok_pin = pinocchio_dls(hand, c[:n_pin], m[:n_pin])
        pin_ms = (time.perf_counter() - t0) * 1e3 * B_IK / n_pin
        rows.append({"hand": name, "fingers": hand.n_fingers, "dof": hand.dof, "B": B_IK, "median_ms": t["median_ms"],
                     "success": float(res.success.mean()), "residual_median_mm": float(np.median(res.residual) * 1e3),
                     "pinocchio_loop_ms": pin_ms, "pinocchio_success": float(ok_pin.mean()),
                     "ratio": pin_ms / t["median_ms"]})
        print(f"IK {name:16s} {t['median_ms']:8.1f} ms, success {res.success.mean():.3f}, "
              f"pinocchio loop {pin_ms:8.1f} ms ({ok_pin.mean():.2f})")
    return rows


def test_instances(n: int, seed: int = 0) -> list[tuple[str, int]]:
    """n held-out (object, scale) pairs, one per object, seeded."""
    ids = load_split("test")
    rng = np.random.default_rng(seed)
    chosen = rng.permutation(len(ids))
    return [(ids[i], int(rng.integers(0, 5))) for i in chosen[: n * 2]]


def bench_oracle_and_baseline(n_objects: int) -> tuple[list[dict[str, object]], list[dict[str, object]]]:
    hands = {"2 fingers": load_catalog_hand("panda-hand"), "3 fingers": load_catalog_hand("allegro-3f")}
    clouds = []
    for obj, scale in test_instances(n_objects):
        try:
            inst = object_instance(obj, scale)
        except ValueError:
            continue  # a skipped (broken) object
        rc = inst.cloud()
        clouds.append((inst.instance_id, rc.points, rc.normals))
        if len(clouds) == n_objects:
            break
    oracle_rows, base_rows = [], []
    for label, hand in hands.items():
        # Oracle cost per candidate: 256 candidates of the first cloud that pass force closure, of its heuristics.
        from unigrasp.grasp.force_closure import force_closure
        from unigrasp.grasp.heuristics import enumerate_candidates

        _, pts, nrm = clouds[0]
        cloud = Cloud(pts, nrm)
        sets = enumerate_candidates(pts, nrm, hand.n_fingers, max_candidates=4000, seed=0)
        fc, _ = force_closure(pts[sets], nrm[sets], centroid=cloud.centroid, radius=cloud.radius)
        sets = sets[fc][:256]
        t = time_call(lambda hand=hand, cloud=cloud, sets=sets: validate(hand, cloud, sets, support_plane=TABLE),
                      repeat=3, warmup=1)
        oracle_rows.append({"hand": hand.name, "fingers": label, "candidates": len(sets),
                            "ms_per_candidate": t["median_ms"] / max(len(sets), 1)})
        times, found = [], []
        for _iid, pts, _nrm in tqdm(clouds, desc=f"baseline {hand.name}", unit="object"):
            res = plan_baseline(hand, pts, None, top_k=1, support_plane=TABLE, timeout_s=10.0)
            found.append(bool(res.grasps))
            times.append(res.timing_ms["total"])
        base_rows.append({"hand": hand.name, "fingers": label, "objects": len(clouds),
                          "success": float(np.mean(found)), "median_ms": float(np.median(times)),
                          "p90_ms": float(np.percentile(times, 90))})
        print(f"baseline {hand.name}: success {np.mean(found):.2f}, median {np.median(times):.0f} ms")
    return oracle_rows, base_rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--objects", type=int, default=50)
    args = ap.parse_args()
    ik_rows = bench_ik()
    oracle_rows, base_rows = bench_oracle_and_baseline(args.objects)
    write_json("grasp", {"ik": ik_rows, "oracle": oracle_rows, "baseline": base_rows,
                         "ik_target_ms_3_fingers": IK_TARGET_MS})
    lines = [f"Batched IK, B = {B_IK} reachable targets (FK of random configurations and root poses) per hand; "
             f"target for 3 fingers <= {IK_TARGET_MS:.0f} ms, >= 99 % success. The pinocchio column solves the same "
             "residual one candidate at a time with pinocchio's kinematics (timed on 32, scaled to 256; the "
             "finger assignment given, so it does less work than ours).", "",
             "| hand | fingers | DoF | ours (median ms) | success | median residual (mm) | pinocchio loop (ms) "
             "| its success | ratio |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in ik_rows:
        lines.append(f"| {r['hand']} | {r['fingers']} | {r['dof']} | {r['median_ms']:.1f} | {r['success']:.3f} | "
                     f"{r['residual_median_mm']:.2f} | {r['pinocchio_loop_ms']:.0f} | {r['pinocchio_success']:.2f} | "
                     f"{r['ratio']:.1f}x |")
    lines += ["", "Oracle (force closure + IK + collision, table present), 256 force-closure candidates of one "
              "held-out object's heuristic sets:", "", "| hand | ms per candidate |", "|---|---:|"]
    lines += [f"| {r['hand']} ({r['fingers']}) | {r['ms_per_candidate']:.2f} |" for r in oracle_rows]
    lines += ["", f"Analytic baseline (paper's B rows: estimated normals, heuristics, force closure by quality, "
              f"oracle until one is valid or 10 s), {base_rows[0]['objects']} held-out objects (test split, one "
              "seeded scale each), fused 8-view clouds, table at z = 0:", "",
              "| hand | success | median time (ms) | p90 (ms) |", "|---|---:|---:|---:|"]
    lines += [f"| {r['hand']} ({r['fingers']}) | {r['success']:.2f} | {r['median_ms']:.0f} | {r['p90_ms']:.0f} |"
              for r in base_rows]
    write_section("Grasp analysis", "python benchmarks/grasp.py", "\n".join(lines))


if __name__ == "__main__":
    main()
