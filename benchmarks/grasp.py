"""Grasp analysis: batched IK per catalog hand against a pinocchio per-candidate loop, the oracle's
time per candidate, and the analytic baseline on 50 held-out objects for a 2- and a 3-finger hand.
(Force-closure throughput has its own benchmark, benchmarks/force_closure.py.)

Run: ``python benchmarks/grasp.py [--objects 50]`` -> results/grasp.json and a section of docs/RESULTS.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from functools import partial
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
from unigrasp.grasp.ik import (
    DAMP0,
    DAMP_DOWN,
    DAMP_UP,
    DONE_ANG,
    DONE_POS,
    ITERATIONS,
    SETTLE_GAIN,
    SETTLE_ITERATIONS,
    STALL_ITERATIONS,
    W_N,
    _exp_so3,
    _skew,
    lm_compiled,
    rank_assignments,
    seed_poses,
    solve_ik,
)
from unigrasp.grasp.oracle import Cloud, validate
from unigrasp.hands.model.hand import Hand
from unigrasp.hands.sources.catalog import catalog, load_catalog_hand

B_IK = 256
IK_TARGET_MS = 50.0  # DESIGN section 9, 3 fingers
IK_TARGET_5F_MS = 150.0  # issue 9, the 5-finger Shadow
TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)


def reachable_targets(hand: Hand, B: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Contacts made by FK of random configurations and root poses (the tests' definition of reachable)."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(hand.lower, hand.upper, (B, hand.dof))
    p, n = hand.tip_frames(x)
    R = _exp_so3(rng.normal(size=(B, 3)) * 2)
    t = rng.normal(size=(B, 3)) * 0.1
    return np.einsum("bij,bkj->bki", R, p) + t[:, None], -np.einsum("bij,bkj->bki", R, n)


class PinocchioTips:
    """Tip points, pad normals and their Jacobians w.r.t. the independent joints x, from pinocchio's own
    kinematics (computeJointJacobians + frame Jacobians, LOCAL_WORLD_ALIGNED), in the hand root frame.
    Everything that maps x to pinocchio's q and its Jacobian columns back to x is precomputed here, so
    that only pinocchio's work and a few array products remain in the loop."""

    def __init__(self, hand: Hand) -> None:
        tree = hand.tree
        self.model, self.frames = tree.pin_model_with_points(hand.tip_links, hand.tip_offsets)
        self.data = self.model.createData()
        self.root_inv = np.linalg.inv(tree.pin_root)
        self.normals = hand.tip_normals
        joints = [self.model.joints[self.model.getJointId(n)] for n in tree.joint_names]
        self.cols = np.array([j.idx_v for j in joints])
        self.iq = np.array([j.idx_q for j in joints])
        self.cont = tree.continuous.copy()
        self.A, self.b = tree.A, tree.b
        self.q0 = pin.neutral(self.model)

    def q(self, x: np.ndarray) -> np.ndarray:
        qq = self.A @ x + self.b
        out = self.q0.copy()
        out[self.iq[~self.cont]] = qq[~self.cont]
        out[self.iq[self.cont]], out[self.iq[self.cont] + 1] = np.cos(qq[self.cont]), np.sin(qq[self.cont])
        return out

    def __call__(self, x: np.ndarray, jac: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """x (d,) -> p (k, 3), n (k, 3), J (k, 6, d) rows [v; w] (None without ``jac``)."""
        q = self.q(x)
        if jac:
            pin.computeJointJacobians(self.model, self.data, q)
            pin.updateFramePlacements(self.model, self.data)
        else:
            pin.framesForwardKinematics(self.model, self.data, q)
        Rr = self.root_inv[:3, :3]
        p, n, J = [], [], []
        for k, fid in enumerate(self.frames):
            oMf = self.root_inv @ self.data.oMf[fid].homogeneous
            p.append(oMf[:3, 3])
            n.append(oMf[:3, :3] @ self.normals[k])
            if jac:
                Jf = pin.getFrameJacobian(self.model, self.data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
                J.append(np.vstack([Rr @ Jf[:3], Rr @ Jf[3:]])[:, self.cols] @ self.A)
        return np.array(p), np.array(n), (np.array(J) if jac else None)


def pinocchio_lm(hand: Hand, R0: np.ndarray, t0: np.ndarray, x0: np.ndarray, c: np.ndarray, m: np.ndarray,
                 iterations: int = ITERATIONS) -> tuple[np.ndarray, np.ndarray]:
    """:func:`unigrasp.grasp.ik.lm_reference`'s LM, step for step (residual, damping schedule, joint-limit
    active set, stopping rules: done, stalled, settled), one problem at a time on pinocchio's kinematics.
    Returns pos_err (N, k) and ang_err (N, k) in degrees."""
    tips = PinocchioTips(hand)
    N, k = len(c), c.shape[1]
    D = 6 + hand.dof
    done_pos, done_ang = DONE_POS * CONTACT_TOL_M, DONE_ANG * NORMAL_TOL_DEG

    def evaluate(R: np.ndarray, t: np.ndarray, x: np.ndarray, b: int) -> tuple[np.ndarray, ...]:
        p, n, J = tips(x)
        assert J is not None
        pw, nw = p @ R.T + t, n @ R.T
        r = np.concatenate([(pw - c[b]).ravel(), (W_N * (nw + m[b])).ravel()])
        Jr = np.zeros((2, k, 3, D))
        Jr[0, :, :, :3] = np.eye(3)
        Jr[0, :, :, 3:6] = -_skew(pw)
        Jr[0, :, :, 6:] = R @ J[:, :3]
        Sn = -W_N * _skew(nw)
        Jr[1, :, :, 3:6] = Sn
        Jr[1, :, :, 6:] = Sn @ (R @ J[:, 3:])
        Jf = Jr.reshape(6 * k, D)
        pos = np.linalg.norm(pw - c[b], axis=1)
        ang = np.degrees(np.arccos(np.clip(-np.einsum("ki,ki->k", nw, m[b]), -1.0, 1.0)))
        return r @ r, Jf.T @ Jf, Jf.T @ r, pos, ang

    pos_out, ang_out = np.zeros((N, k)), np.zeros((N, k))
    for b in range(N):
        R, t, x = R0[b].copy(), t0[b].copy(), x0[b].copy()
        cost, H, g, pos, ang = evaluate(R, t, x, b)
        damp, stall, settle = DAMP0, 0, 0
        for _ in range(iterations):
            if ((pos < done_pos).all() and (ang < done_ang).all()) or stall >= STALL_ITERATIONS or (
                    settle >= SETTLE_ITERATIONS):
                break
            frozen = np.r_[np.zeros(6, dtype=bool), ((x <= hand.lower + 1e-12) & (g[6:] > 0))
                           | ((x >= hand.upper - 1e-12) & (g[6:] < 0))]
            Hf = np.where(frozen[:, None] | frozen[None, :], 0.0, H)
            gf = np.where(frozen, 0.0, g)
            Hd = Hf + np.diag(damp * np.diag(Hf) + 1e-12 + frozen)
            step = -np.linalg.solve(Hd, gf)
            Rot = _exp_so3(step[3:6])
            Rn, tn, xn = Rot @ R, Rot @ t + step[:3], hand.clip(x + step[6:])
            cost_n, Hn, gn, pos_n, ang_n = evaluate(Rn, tn, xn, b)
            stall = 0 if cost_n < 0.99 * cost else stall + 1
            good = (pos < CONTACT_TOL_M).all() and (ang < NORMAL_TOL_DEG).all()
            settle = settle + 1 if good and not cost_n < (1.0 - SETTLE_GAIN) * cost else 0
            if cost_n < cost:
                R, t, x, cost, H, g, pos, ang = Rn, tn, xn, cost_n, Hn, gn, pos_n, ang_n
                damp = max(damp * DAMP_DOWN, 1e-7)
            else:
                damp = min(damp * DAMP_UP, 1e7)
        pos_out[b], ang_out[b] = pos, ang
    return pos_out, ang_out


def first_round(hand: Hand, c: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, ...]:
    """solve_ik's first-round problems: the best-ranked assignment, the central seed and its pose (for 2
    fingers the first roll). Returns R0 (N, 3, 3), t0 (N, 3), x0 (N, d), c, m (N, k, 3)."""
    if hand.n_fingers >= 3:
        a = rank_assignments(hand, c, m)[:, 0]
        c, m = np.take_along_axis(c, a[..., None], 1), np.take_along_axis(m, a[..., None], 1)
    R0, t0 = seed_poses(hand, c, hand.central[None], normals=m)
    return R0[:, 0], t0[:, 0], np.repeat(hand.central[None], len(c), 0), c, m


def bench_ik() -> list[dict[str, object]]:
    rows = []
    for name in catalog():
        hand = load_catalog_hand(name)
        c, m = reachable_targets(hand, B_IK)
        res = solve_ik(hand, c, m)
        t = time_call(partial(solve_ik, hand, c, m), repeat=7, warmup=1)
        # The fair comparison: the same LM on the same first-round problems, ours compiled and batched,
        # pinocchio's kinematics one problem at a time (x -> q maps precomputed).
        R0, t0, x0, c0, m0 = first_round(hand, c, m)
        ours = time_call(partial(lm_compiled, hand, R0, t0, x0, c0, m0, ITERATIONS), repeat=7, warmup=1)
        n_pin = min(B_IK, 64)  # one problem at a time: time a slice and scale
        _, _, _, pos_o, ang_o = lm_compiled(hand, R0, t0, x0, c0, m0, ITERATIONS)
        ok_ours_rate = float(np.mean((pos_o < CONTACT_TOL_M).all(1) & (ang_o < NORMAL_TOL_DEG).all(1)))
        t_pin = time.perf_counter()
        pos_p, ang_p = pinocchio_lm(hand, R0[:n_pin], t0[:n_pin], x0[:n_pin], c0[:n_pin], m0[:n_pin])
        pin_ms = (time.perf_counter() - t_pin) * 1e3 * B_IK / n_pin
        ok_pin = float(np.mean((pos_p < CONTACT_TOL_M).all(1) & (ang_p < NORMAL_TOL_DEG).all(1)))
        # Same LM, same answers: the share of the slice where both end within 1e-6 m of each other.
        agree = float(np.mean(np.abs(pos_p - pos_o[:n_pin]).max(1) < 1e-6))
        rows.append({"hand": name, "fingers": hand.n_fingers, "dof": hand.dof, "B": B_IK, "median_ms": t["median_ms"],
                     "success": float(res.success.mean()), "residual_median_mm": float(np.median(res.residual) * 1e3),
                     "lm_round_ms": ours["median_ms"], "lm_round_success": ok_ours_rate,
                     "pinocchio_lm_ms": pin_ms, "pinocchio_success": ok_pin, "pinocchio_agree": agree,
                     "ratio": pin_ms / ours["median_ms"]})
        print(f"IK {name:16s} {t['median_ms']:8.1f} ms, success {res.success.mean():.3f}; first round ours "
              f"{ours['median_ms']:.1f} ms ({ok_ours_rate:.2f}), pinocchio {pin_ms:.0f} ms ({ok_pin:.2f}, same answer "
              f"{agree:.2f})", flush=True)
    return rows


def test_instances(n: int, seed: int = 0) -> list[tuple[str, int]]:
    """n held-out (object, scale) pairs, one per object, seeded."""
    ids = load_split("test")
    rng = np.random.default_rng(seed)
    chosen = rng.permutation(len(ids))
    return [(ids[i], int(rng.integers(0, 5))) for i in chosen[: n * 2]]


def held_out_objects(n: int) -> list[tuple[str, int]]:
    """The first n (object, scale) pairs of the test split that build (one seeded scale each)."""
    out = []
    for obj, scale in test_instances(n):
        try:
            object_instance(obj, scale)
        except ValueError:
            continue  # a broken object of the split
        out.append((obj, scale))
        if len(out) == n:
            break
    return out


def bench_oracle_and_baseline(n_objects: int) -> tuple[list[dict[str, object]], list[dict[str, object]]]:
    hands = {"2 fingers": load_catalog_hand("panda-hand"), "3 fingers": load_catalog_hand("allegro-3f")}
    clouds = []
    for obj, scale in held_out_objects(n_objects):
        inst = object_instance(obj, scale)
        rc = inst.cloud()
        clouds.append((inst.instance_id, rc.points, rc.normals))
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


def ik_section(ik_rows: list[dict[str, object]]) -> str:
    lines = [f"Batched IK, B = {B_IK} reachable targets (FK of random configurations and root poses) per hand; "
             f"targets <= {IK_TARGET_MS:.0f} ms for 3 fingers and <= {IK_TARGET_5F_MS:.0f} ms for 5, >= 99 % "
             "success. solve_ik runs its whole staged search (assignments, retry seeds); the LM is compiled "
             "(numba). Fair pinocchio comparison: the same LM and stopping rule on the same first-round problems "
             "(best assignment, central seed), ours compiled over the batch against pinocchio's kinematics one "
             "problem at a time (x -> q maps precomputed; timed on 64, scaled to 256); 'same answer': the share "
             "of those 64 where both end within 1 um.", "",
             "| hand | fingers | DoF | solve_ik (median ms) | success | median residual (mm) | first round, ours "
             "(ms) | pinocchio, same LM (ms) | same answer | ratio |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in ik_rows:
        lines.append(f"| {r['hand']} | {r['fingers']} | {r['dof']} | {r['median_ms']:.1f} | {r['success']:.3f} | "
                     f"{r['residual_median_mm']:.2f} | {r['lm_round_ms']:.1f} | {r['pinocchio_lm_ms']:.0f} | "
                     f"{r['pinocchio_agree']:.2f} | {r['ratio']:.0f}x |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--objects", type=int, default=50)
    ap.add_argument("--ik-only", action="store_true", help="only the IK table (its own section and JSON)")
    args = ap.parse_args()
    ik_rows = bench_ik()
    write_json("grasp_ik", {"ik": ik_rows, "ik_target_ms_3_fingers": IK_TARGET_MS,
                            "ik_target_ms_5_fingers": IK_TARGET_5F_MS})
    write_section("Grasp IK", "python benchmarks/grasp.py --ik-only", ik_section(ik_rows))
    if args.ik_only:
        return
    oracle_rows, base_rows = bench_oracle_and_baseline(args.objects)
    write_json("grasp", {"oracle": oracle_rows, "baseline": base_rows})
    lines = ["IK: see the Grasp IK section. Oracle (force closure + IK + collision, table present), 256 "
             "force-closure candidates of one held-out object's heuristic sets:", "", "| hand | ms per candidate |",
             "|---|---:|"]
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
