"""The IK kernel's step solve by blocks against one dense factorisation, on the same problems, alternating.

Each LM step solves the (6 + d) normal equations. They are an arrow: the root twist against every joint, and
each finger's joints against that finger's own (:func:`unigrasp.grasp.ik_kernel.joint_blocks`), so the kernel
solves them by blocks (:func:`unigrasp.grasp.ik_kernel._arrow_solve`). This times ``lm_compiled`` both ways on
the same batch of reachable problems per hand (targets from the hand's own fingertips at random joint values,
moved by a random rigid motion and 2 mm of noise, the central configuration and the fitted pose as seeds),
the two alternating repeat by repeat, and checks that they reach the same solutions::

    python benchmarks/ik_solve.py --hands tiago-hand shadow allegro allegro-3f robotiq-3f panda-hand

Writes results/ik_solve.json and the section "IK step solve" of docs/RESULTS.md.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from common import ROOT, publish


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hands", nargs="+", required=True)
    ap.add_argument("--problems", type=int, default=512)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--name", default="ik_solve")
    args = ap.parse_args()

    sys.path.insert(0, str(ROOT))
    from training.data.hands import load_dataset_hand
    from unigrasp.constants import CONTACT_TOL_M, NORMAL_TOL_DEG
    from unigrasp.grasp.ik import ITERATIONS, _exp_so3, lm_compiled, seed_poses
    from unigrasp.grasp.ik_kernel import kernel_data

    rows = []
    for name in args.hands:
        hand = load_dataset_hand(name)
        rng = np.random.default_rng(0)
        B = args.problems
        p, n = hand.tip_frames(rng.uniform(hand.lower, hand.upper, (B, hand.dof)))
        Rm, tm = _exp_so3(rng.normal(size=(B, 3))), rng.normal(size=(B, 3)) * 0.1
        c = np.einsum("bij,bkj->bki", Rm, p) + tm[:, None] + rng.normal(size=p.shape) * 0.002
        m = -np.einsum("bij,bkj->bki", Rm, n)
        x0 = np.repeat(hand.central[None], B, 0)
        R0, t0 = seed_poses(hand, c, hand.central[None], normals=m)
        problem = (hand, R0[:, 0], t0[:, 0], x0, c, m, ITERATIONS)
        out, times = {}, {"blocks": [], "dense": []}
        for dense in (False, True):  # compile both paths before timing
            lm_compiled(*problem, dense=dense)
        for r in range(args.repeats):
            for dense in ((False, True) if r % 2 == 0 else (True, False)):
                t = time.perf_counter()
                out[dense] = lm_compiled(*problem, dense=dense)
                times["dense" if dense else "blocks"].append(time.perf_counter() - t)
        ok = {k: (v[3] < CONTACT_TOL_M).all(1) & (v[4] < NORMAL_TOL_DEG).all(1) for k, v in out.items()}
        blocks = np.diff(kernel_data(hand).bstart).tolist()
        tb, td = float(np.median(times["blocks"])), float(np.median(times["dense"]))
        rows.append({"hand": name, "dof": hand.dof, "blocks": blocks, "problems": B,
                     "blocks_ms": tb * 1e3, "dense_ms": td * 1e3, "ratio": tb / td,
                     "solved_blocks": int(ok[False].sum()), "solved_dense": int(ok[True].sum()),
                     "same_verdict": float((ok[False] == ok[True]).mean()),
                     "max_joint_diff": float(np.abs(out[False][2] - out[True][2]).max())})
        print(rows[-1], flush=True)
    lines = ["| hand | DoF | joint blocks | problems | dense ms | blocks ms | blocks / dense | solved (dense, blocks) "
             "| same verdict | largest joint difference (rad or m) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['hand']} | {r['dof']} | {r['blocks']} | {r['problems']} | {r['dense_ms']:.1f} | "
                     f"{r['blocks_ms']:.1f} | {r['ratio']:.2f} | {r['solved_dense']}, {r['solved_blocks']} | "
                     f"{100 * r['same_verdict']:.1f} % | {r['max_joint_diff']:.1e} |")
    table = "\n".join(lines) + (
        f"\n\nOne `lm_compiled` call on the batch, {args.repeats} repeats per solve alternating (which goes first "
        "alternates too), medians; 'solved': problems within the contact tolerances (5 mm, the normal angle); "
        "'same verdict': the share of problems both solves call solved or both unsolved.")
    publish(args.name, "IK step solve", {"rows": rows, "repeats": args.repeats}, table)
    print(table)


if __name__ == "__main__":
    main()
