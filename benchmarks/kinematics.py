"""Batched FK + tip Jacobians against pinocchio's own per-configuration loop; hand load/sample times.

Run: ``python benchmarks/kinematics.py`` -> results/kinematics.json and a section of docs/RESULTS.md.

``--load-only [--before-src DIR]`` measures registration cost only (load time and peak memory per catalog
hand and for the generated high-poly hand, each in a fresh process, see ``benchmarks/load_cost.py``) ->
results/load_cost.json and the section "Hand registration cost"; with ``--before-src`` (a source tree of
an older commit, e.g. ``git archive f40cd65 unigrasp | tar -x -C /tmp/before``) the same hands are also
measured on that code, side by side.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import time_call, write_json, write_section

from unigrasp.hands.model.hand import Hand
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.sources.catalog import catalog, catalog_bundle
from unigrasp.hands.upload.meshes import clear_cache

TARGET_MS = 5.0  # DESIGN section 9: B = 1024, 16-DoF hand
#: Issue 8: a 16-DoF hand with 20 k faces per link registers in at most this long.
LOAD_TARGET_S = 2.0
#: Faces per link of the generated high-poly hand; the old code is run on the small ones only (its peak
#: memory grows with faces x finger vertices: ~2.7 GB at 5 k faces, tens of GB at 20 k).
HIGH_POLY_FACES, HIGH_POLY_FACES_BEFORE = (1280, 5120, 20480), (1280, 5120)
LOAD_REPEAT = 3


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


def _load_cost(hand: str, src: Path | None) -> dict[str, Any]:
    """Median of LOAD_REPEAT fresh-process runs of benchmarks/load_cost.py (times and peak memory)."""
    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = str(src)
    runs = []
    for _ in range(LOAD_REPEAT):
        out = subprocess.run([sys.executable, str(Path(__file__).with_name("load_cost.py")), hand], env=env,
                             capture_output=True, text=True, timeout=900, check=True).stdout
        runs.append(json.loads(out.strip().splitlines()[-1]))
    row = dict(runs[0])
    for key in ("load_s", "register_s", "peak_mb", "hulls_s", "hulls_peak_mb"):
        row[key] = float(np.median([r[key] for r in runs]))
    return row


def load_costs(before_src: Path | None) -> None:
    """Registration cost per catalog hand and per high-poly size, now (and on ``before_src``)."""
    names = list(catalog())
    load0 = os.getloadavg()[0]
    after = {h: _load_cost(h, None) for h in names + [f"high-poly:{f}" for f in HIGH_POLY_FACES]}
    before: dict[str, dict[str, Any]] = {}
    if before_src is not None:
        before = {h: _load_cost(h, before_src) for h in names + [f"high-poly:{f}" for f in HIGH_POLY_FACES_BEFORE]}
    for h, r in after.items():
        b = before.get(h)
        print(f"{h:18s} load {r['load_s']:.3f} s, register {r['register_s']:.3f} s, peak {r['peak_mb']:.0f} MB"
              + (f" | before: {b['load_s']:.3f} s, {b['peak_mb']:.0f} MB" if b else ""))
    top = after[f"high-poly:{HIGH_POLY_FACES[-1]}"]
    load = (load0, os.getloadavg()[0])  # the machine is shared: say how busy it was
    write_json("load_cost", {"repeat": LOAD_REPEAT, "loadavg_1min_start_end": load, "target_s": LOAD_TARGET_S,
                             "met": top["load_s"] <= LOAD_TARGET_S,
                             "before_src": str(before_src) if before_src else None, "after": after, "before": before})
    table = ["| hand | DoF | meshes | faces (max per link / total) | load (s) | load + samples (s) | peak (MB) "
             "| before: load + samples (s) | before: peak (MB) | grasp-layer hulls (s) | hulls peak (MB) |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for h, r in after.items():
        b = before.get(h)
        was = f"{b['register_s']:.3f} | {b['peak_mb']:.0f}" if b else "not run | not run"
        table.append(f"| {h} | {r['dof']} | {r['links_with_mesh']} | {r['max_faces_per_link']} / {r['total_faces']} | "
                     f"{r['load_s']:.3f} | {r['register_s']:.3f} | {r['peak_mb']:.0f} | {was} | {r['hulls_s']:.3f} | "
                     f"{r['hulls_peak_mb']:.0f} |")
    table += ["", f"Median of {LOAD_REPEAT} runs, each in a fresh process (cold mesh cache). Load = open the bundle "
              "+ `load_hand` (fingers, contact pads); samples = the surface samples (the hands layer ends here); "
              "hulls = `unigrasp.grasp.collision.collision_model` (the grasp layer's, timed apart, on the current "
              "code only). Peak = resident-set high-water mark during the stage minus the resident set before it. "
              f"Target (issue 8): the 16-DoF high-poly hand loads in <= {LOAD_TARGET_S:g} s: "
              f"{'met' if top['load_s'] <= LOAD_TARGET_S else 'NOT met'} ({top['load_s']:.2f} s). "
              "The old code was not run at 20 k faces per link: its peak grows with faces x finger vertices "
              f"(about 16x the 5 k figure). Machine load average (1 min) at start and end: {load[0]:.1f}, "
              f"{load[1]:.1f} on {os.cpu_count()} CPUs shared with other jobs: times are upper bounds."]
    command = "python benchmarks/kinematics.py --load-only" + (
        f" --before-src {before_src} ({before_src}: git archive f40cd65 unigrasp)" if before_src else "")
    write_section("Hand registration cost", command, "\n".join(table))


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--load-only", action="store_true", help="only the registration-cost table")
    ap.add_argument("--before-src", type=Path, default=None, help="older source tree measured side by side")
    args = ap.parse_args()
    if not args.load_only:
        main()
    load_costs(args.before_src)
