"""What the trained stage of a PSSN sees: the share of labelled positives in the earlier stages' kept lists.

Training stage n with teacher forcing keeps the labelled positives in the lists of stages 1 .. n-1 (all of
them, or the parts of at most ``forced_sets`` positives: training.train_pssn.forced_subset); at serve time
the frozen stages choose alone. This runs a checkpoint's first stages on training samples each way and
counts, per hand (procedural grippers together), the median share of positives among the points kept by
stage 1 (K1) and among the sets kept by stage n - 1 (the lists stage n extends)::

    python benchmarks/forced_lists.py --pssn runs/wide/pssn-3/stage2/last.pt --stage 3 --caps 2 8 --results

Positives are the oracle-verified labels (``verified_only``), so "unforced" counts only the labelled sets the
frozen stages keep, not every valid set they keep (most of those were never checked).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.accuracy import Network
from benchmarks.common import publish
from training.data.pssn_dataset import PSSNDataset, collate, hand_group
from training.train_pssn import forced_subset, hand_features, list_labels, positive_marks


def measure(pssn: str, dataset: str, split: str, stage: int, caps: list[int], samples: int,
            autoencoder: str) -> dict[str, object]:
    model = Network(Path(pssn)).model
    n = model.cfg.n_fingers
    if not 2 <= stage <= n:
        raise ValueError(f"--stage must be 2..{n}: the stage whose input lists are counted")
    data = PSSNDataset(dataset, split, n, model.cfg.encoder.npoints, hand_features(autoencoder), verified_only=True)
    pick = np.random.default_rng(0).choice(len(data), min(samples, len(data)), replace=False)
    modes = ["unforced", "all", *[f"cap {c}" for c in caps]]
    shares: dict[tuple[str, str], list[tuple[float, float]]] = {}
    for i in sorted(pick.tolist()):
        b = collate([data[i]])
        L, pos = b["points"].shape[1], b["positives"]  # type: ignore[union-attr]
        group = hand_group(data.refs[i].hand)
        for mode in modes:
            force = None
            if mode == "all":
                force = positive_marks(pos, L, stage)  # type: ignore[arg-type]
            elif mode != "unforced":
                kept = forced_subset(pos, stage, int(mode.split()[1]),  # type: ignore[arg-type]
                                     torch.Generator().manual_seed(i))
                force = positive_marks(kept, L, stage)
            with torch.no_grad():
                out = model(b["points"], b["centres"], b["hand"], stages=stage - 1, normals=b["normals"],
                            force=force)
            s1 = list_labels(pos, L, 1, out["s1"].unsqueeze(-1)).mean().item()  # type: ignore[arg-type]
            last = list_labels(pos, L, stage - 1, out["sets"]).mean().item()  # type: ignore[arg-type]
            shares.setdefault((group, mode), []).append((s1, last))
    rows = [{"hand": g, "mode": m, "samples": len(v), "s1_share": float(np.median([a for a, _ in v])),
             "last_share": float(np.median([c for _, c in v]))} for (g, m), v in sorted(shares.items())]
    return {"pssn": pssn, "dataset": dataset, "split": split, "stage": stage, "rows": rows}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pssn", required=True, help="a PSSN checkpoint whose stages 1 .. stage-1 are trained")
    ap.add_argument("--dataset", default="data/dataset/cpu")
    ap.add_argument("--split", default="train")
    ap.add_argument("--stage", type=int, default=3, help="the stage trained: its input lists are counted")
    ap.add_argument("--caps", type=int, nargs="*", default=[8], help="forced_sets values to count beside")
    ap.add_argument("--samples", type=int, default=60)
    ap.add_argument("--autoencoder", default="models/gripper_encoder.onnx")
    ap.add_argument("--results", action="store_true", help="write results/forced_lists.json and docs/RESULTS.md")
    args = ap.parse_args()
    r = measure(args.pssn, args.dataset, args.split, args.stage, args.caps, args.samples, args.autoencoder)
    lines = [f"| hand | forcing | samples | positives among stage 1's kept points | among stage {args.stage - 1}'s "
             "kept sets |", "|---|---|---|---|---|"]
    for row in r["rows"]:  # type: ignore[attr-defined]
        lines.append(f"| {row['hand']} | {row['mode']} | {row['samples']} | {row['s1_share']:.0%} "
                     f"| {row['last_share']:.0%} |")
    table = "\n".join(lines)
    print(table)
    if args.results:
        publish("forced_lists", "Forced lists", r, table)


if __name__ == "__main__":
    main()
