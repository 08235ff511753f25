"""The table-clearance filter (unigrasp.grasp.clearance) against a dataset's oracle labels: per hand, the share
of the oracle-checked sets it would drop, and how many of the oracle's valid sets among them.

The labels must come from an oracle that saw every set (a build before the filter existed, LABELS_REVISION 1:
with the filter in place the checked sets all pass it). Each slack is tried; SLACK_M is the one in use.

Run: ``python benchmarks/clearance.py --dataset data/dataset/cpu [--hands allegro-3f,...]`` ->
results/clearance.json and the section "Table clearance" of docs/RESULTS.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import h5py  # noqa: E402
import numpy as np  # noqa: E402

from benchmarks.common import machine, write_json, write_section  # noqa: E402
from training.data.generate import SOURCE_ORACLE, TABLE  # noqa: E402
from training.data.hands import load_dataset_hand  # noqa: E402
from training.data.samples import candidate_sets  # noqa: E402
from training.data.shards import read_shard  # noqa: E402
from unigrasp.grasp.clearance import SLACK_M, clears_support  # noqa: E402

SLACKS_M = (0.007, 0.004, 0.002, 0.0)
CATALOG = ("allegro-3f", "jaco-3f", "robotiq-3f", "panda-hand", "pr2-gripper", "wsg-50", "robotiq-2f-140")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dataset", default="data/dataset/cpu")
    ap.add_argument("--hands", default=",".join(CATALOG))
    ap.add_argument("--split", default="train")
    args = ap.parse_args()
    root = Path(args.dataset)
    hands = args.hands.split(",")
    t0 = time.perf_counter()
    counts = {h: np.zeros((len(SLACKS_M), 4), dtype=np.int64) for h in hands}  # checked, valid, dropped, valid dropped
    pairs = sorted((root / "pairs" / args.split).glob("*/*.h5"))
    for i, path in enumerate(pairs):
        with h5py.File(path, "r") as f:
            present = [h for h in hands if h in f]
            if not present:
                continue
            inst = read_shard(root / "instances" / args.split / f"{f.attrs['instance_id']}.h5")
            pts, nrm = inst["points"].astype(float), inst["normals"].astype(float)
            for h in present:
                g = f[h]
                k = int(g.attrs["k"])
                fc = inst["fc"].get(f"k{k}", {}).get("sets", np.zeros((0, k)))
                sets = candidate_sets(fc, g, k)
                checked = np.flatnonzero(g["source"][:] == SOURCE_ORACLE)
                valid = g["label"][:][checked] == 1
                hand = load_dataset_hand(h)
                for s, slack in enumerate(SLACKS_M):
                    ok = clears_support(hand, pts, nrm, sets[checked], TABLE, slack=slack)
                    counts[h][s] += [len(checked), valid.sum(), (~ok).sum(), (valid & ~ok).sum()]
        if (i + 1) % 100 == 0:
            print(f"  {i + 1}/{len(pairs)} pair shards, {time.perf_counter() - t0:.0f} s", flush=True)
    rows = []
    for h in hands:
        for s, slack in enumerate(SLACKS_M):
            n, v, d, vd = (int(x) for x in counts[h][s])
            rows.append({"hand": h, "slack_m": slack, "in_use": slack == SLACK_M, "checked": n, "valid": v,
                         "dropped": d, "valid_dropped": vd,
                         "valid_rate_before": v / max(n, 1), "valid_rate_after": (v - vd) / max(n - d, 1)})
    write_json("clearance", {"machine": machine(), "dataset": str(root), "split": args.split, "rows": rows,
                             "seconds": time.perf_counter() - t0})
    lines = ["| hand | slack | checked | valid | dropped | valid among dropped | valid rate before -> after |",
             "|---|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        mark = " (in use)" if r["in_use"] else ""
        lines.append(f"| {r['hand']} | {r['slack_m'] * 1000:.0f} mm{mark} | {r['checked']} | {r['valid']} | "
                     f"{100 * r['dropped'] / max(r['checked'], 1):.0f} % | {r['valid_dropped']} | "
                     f"{100 * r['valid_rate_before']:.1f} -> {100 * r['valid_rate_after']:.1f} % |")
    total_valid = sum(r["valid"] for r in rows if r["in_use"])
    total_drop = sum(r["valid_dropped"] for r in rows if r["in_use"])
    text = ("The filter drops a set when one of its contacts lies too close to the table for any finger to touch it "
            "with its distal phalanx above the table (at the best roll about the contact normal, the pad tilted "
            "by up to the IK's 30 degrees, minus the slack). Reference: the oracle labels of the dataset's "
            f"{args.split} split built before the filter existed (every checked set was seen by the oracle). "
            f"At the slack in use, {total_drop} of {total_valid} oracle-valid sets are dropped.\n\n" + "\n".join(lines))
    write_section("Table clearance", f"python benchmarks/clearance.py --dataset {args.dataset}", text)
    print(text)


if __name__ == "__main__":
    main()
