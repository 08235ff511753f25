"""How many of the oracle's valid sets the PSSN stage masks let through (the ceiling of any ranking).

A set is built one contact at a time (stage n extends the sets of stage n - 1 by one point), and between
stages the heuristic masks (training/models/masks.py) drop extensions. A valid set can be output only if
some order of its members passes every mask on the way; this counts, per finger count and mask form,
the share of the dataset's oracle-verified positive sets that have such an order, on the cloud's own
normals (the shipped networks take them as an input)::

    python benchmarks/mask_recall.py --dataset data/dataset/cpu-many --fingers 4 5 --results
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import publish
from training.data.samples import index_samples, load_sample
from training.models.config import PSSNConfig
from training.models.masks import stage_mask


def orders_pass(points: np.ndarray, normals: np.ndarray, sets: np.ndarray, cfg: PSSNConfig) -> np.ndarray:
    """sets (P, k) cloud indices -> (P,) whether some order of each set passes every stage's mask."""
    k = sets.shape[1]
    perms = np.array(list(itertools.permutations(range(k))))  # (R, k)
    ordered = sets[:, perms].reshape(-1, k)  # (P * R, k)
    p = torch.from_numpy(points[ordered]).float()
    n = torch.from_numpy(normals[ordered]).float()
    ok = torch.ones(len(ordered), dtype=torch.bool)
    for m in range(1, k):  # extend the first m members by member m: batch = orders, K = 1, M = 1
        ok &= stage_mask(p[:, None, :m], n[:, None, :m], p[:, m:m + 1], n[:, m:m + 1], cfg).reshape(-1)
    return ok.reshape(len(sets), len(perms)).any(dim=1).numpy()


def measure(root: str, fingers: int, masks: str, min_side_m: float) -> dict[str, object]:
    cfg = PSSNConfig(n_fingers=fingers, masks=masks, normals_input=True, min_side_m=min_side_m)
    passed = total = 0
    per_hand: dict[str, list[int]] = {}
    for split in ("train", "test"):
        for ref in index_samples(root, split, fingers, verified_only=True):
            s = load_sample(ref, verified_only=True)
            sets = s.positives[-1]
            ok = orders_pass(s.points, s.normals, sets, cfg)
            passed += int(ok.sum())
            total += len(sets)
            h = per_hand.setdefault(ref.hand, [0, 0])
            h[0] += int(ok.sum())
            h[1] += len(sets)
    return {"fingers": fingers, "masks": masks, "min_side_m": min_side_m, "valid_sets": total, "pass": passed,
            "share": passed / total if total else None,
            "per_hand": {h: {"pass": a, "valid_sets": b} for h, (a, b) in per_hand.items()}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", default="data/dataset/cpu-many")
    ap.add_argument("--fingers", type=int, nargs="+", default=[4, 5])
    ap.add_argument("--masks", nargs="+", default=["paper", "recall"])
    ap.add_argument("--min-side", type=float, nargs="+", default=[PSSNConfig.min_side_m],
                    help="the masks' least distance between two contacts, m (PSSNConfig.min_side_m)")
    ap.add_argument("--results", action="store_true", help="write results/mask_recall.json and docs/RESULTS.md")
    args = ap.parse_args()
    rows = [measure(args.dataset, f, m, d) for f in args.fingers for m in args.masks for d in args.min_side]
    lines = ["| fingers | masks | least distance | hand | valid sets | pass | share |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        for h, v in r["per_hand"].items():  # type: ignore[attr-defined]
            share = v["pass"] / v["valid_sets"] if v["valid_sets"] else float("nan")
            lines.append(f"| {r['fingers']} | {r['masks']} | {1000 * r['min_side_m']:.0f} mm | {h} "
                         f"| {v['valid_sets']} | {v['pass']} | {share:.1%} |")
    table = "\n".join(lines)
    print(table)
    if args.results:
        publish("mask_recall", "Mask recall", {"dataset": args.dataset, "rows": rows}, table)


if __name__ == "__main__":
    main()
