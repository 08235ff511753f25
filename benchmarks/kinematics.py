"""Batched FK + tip Jacobians against pinocchio's own per-configuration loop; hand load/sample times.

Run: ``python benchmarks/kinematics.py`` -> results/kinematics.json and a section of docs/RESULTS.md.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import time_call, write_json, write_section

from unigrasp.hands.catalog import catalog, catalog_bundle
from unigrasp.hands.hand import Hand
from unigrasp.hands.loader import load_hand
from unigrasp.hands.meshes import clear_cache

TARGET_MS = 5.0  # DESIGN section 9: B = 1024, 16-DoF hand


def ours(hand: Hand, x: np.ndarray) -> None:
    """FK of every link and the tip Jacobians, one batched pass."""
    hand.tree.fk_and_point_jacobians(x, hand.tip_links, hand.tip_offsets)


def pinocchio_loop(hand: Hand, x: np.ndarray, model: pin.Model, data: pin.Data, tips: list[int]) -> None:
    """The same quantities with pinocchio, one configuration at a time (its intended use)."""
    for b in range(len(x)):
        q = hand.tree.pin_q(x[b])
        pin.computeJointJacobians(model, data, q)  # also runs forward kinematics
        pin.updateFramePlacements(model, data)
        for f in tips:
            pin.getFrameJacobian(model, data, f, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)


def main() -> None:
    hand = load_hand(catalog_bundle("allegro"), catalog()["allegro"].options)
    model, tips = hand.tree.pin_model_with_points(hand.tip_links, hand.tip_offsets)
    data = model.createData()
    rng = np.random.default_rng(0)
    rows = []
    for B in (1, 64, 1024):
        x = rng.uniform(hand.lower, hand.upper, size=(B, hand.dof))
        a = time_call(lambda x=x: ours(hand, x), repeat=50 if B < 1024 else 30)
        b = time_call(lambda x=x: pinocchio_loop(hand, x, model, data, tips), repeat=10 if B == 1024 else 30,
                      warmup=1)
        rows.append({"B": B, "ours": a, "pinocchio_loop": b, "speedup": b["median_ms"] / a["median_ms"]})
        print(f"B={B:5d}: ours {a['median_ms']:.3f} ms, pinocchio loop {b['median_ms']:.3f} ms, "
              f"x{b['median_ms'] / a['median_ms']:.1f}")

    hands = []
    for name, entry in catalog().items():
        clear_cache()
        t = time.perf_counter()
        h = load_hand(entry.bundle(), entry.options)
        t_load = time.perf_counter() - t
        t = time.perf_counter()
        h.surface_clouds(h.configurations())
        t_sample = time.perf_counter() - t
        hands.append({"hand": name, "dof": h.dof, "fingers": h.n_fingers, "configurations": len(h.configurations()),
                      "load_s": t_load, "clouds_s": t_sample})
        print(f"{name:16s} load {t_load:.3f} s, clouds {t_sample:.3f} s")

    b1024 = rows[-1]["ours"]["median_ms"]  # type: ignore[index]
    write_json("kinematics", {"hand": "allegro", "dof": hand.dof, "tips": len(tips), "target_ms_B1024": TARGET_MS,
                              "met": b1024 <= TARGET_MS, "batched": rows, "catalog": hands})
    table = ["| B | ours: FK all links + tip Jacobians (median ms) | pinocchio per-config loop (ms) | ratio |",
             "|---:|---:|---:|---:|"]
    for r in rows:
        table.append(f"| {r['B']} | {r['ours']['median_ms']:.3f} | {r['pinocchio_loop']['median_ms']:.3f} | "  # type: ignore[index]
                     f"{r['speedup']:.1f}x |")
    table.append("")
    table.append(f"Allegro hand, {hand.dof} DoF, {len(tips)} tips. Target B = 1024 <= {TARGET_MS} ms: "
                 f"{'met' if b1024 <= TARGET_MS else 'NOT met'} ({b1024:.2f} ms).")
    table.append("")
    table.append("| hand | DoF | fingers | configurations | load (s, cold mesh cache) | surface clouds, all "
                 "configurations (s) |")
    table.append("|---|---:|---:|---:|---:|---:|")
    for h in hands:
        table.append(f"| {h['hand']} | {h['dof']} | {h['fingers']} | {h['configurations']} | {h['load_s']:.3f} | "
                     f"{h['clouds_s']:.3f} |")
    write_section("Kinematics", "python benchmarks/kinematics.py", "\n".join(table))


if __name__ == "__main__":
    main()
