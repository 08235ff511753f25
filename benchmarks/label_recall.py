"""How often each stage's ranked list holds a labelled positive (benchmarks/label_recall.py).

For a PSSN checkpoint and the test cases of a dataset (the accuracy benchmark's cases, at most ``--max-cases``
per hand), per stage s: the list's median length, how often a stored positive s-prefix (within 5 mm, the
accuracy benchmark's label test) is among its first 10 and anywhere in it, and the mean share of the list
that is one. The labels are the sets the dataset's oracle checked and found valid, a sample of the valid
sets; a low figure here with a high oracle Top1 (section "PSSN accuracy") says the network finds valid sets
the labels never saw::

    python benchmarks/label_recall.py --pssn runs/half/pssn-3.pt --dataset data/dataset/cpu-3f-test \\
        --pssn runs/s23/many/pssn-4/stage4/average.pt --dataset data/dataset/cpu-many-wide
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.accuracy import TOP, Network, add_checkpoint_args, cases_by_hand, checkpoint_pairs, label_hits
from benchmarks.common import publish


def recall(checkpoint: Path, dataset: Path, autoencoder: Path, max_cases: int) -> list[dict[str, Any]]:
    from training.data.samples import load_sample
    from training.train_pssn import hand_features

    net = Network(checkpoint)
    feature = hand_features(str(autoencoder))
    rows = []
    for hand, cases in cases_by_hand(dataset, "test", net.n, max_cases).items():
        top = np.zeros(net.n)
        anywhere = np.zeros(net.n)
        share = np.zeros(net.n)
        lengths: list[list[int]] = [[] for _ in range(net.n)]
        for ref in tqdm(cases, desc=f"{net.n} fingers, {hand}"):
            s = load_sample(ref, verified_only=True)
            for st, sets in enumerate(net.stages(s.points, s.normals, feature(ref.hand)), start=1):
                hit = label_hits(s.points, sets, s.positives[st - 1]) if len(sets) else np.zeros(0, dtype=bool)
                top[st - 1] += bool(hit[:TOP].any())
                anywhere[st - 1] += bool(hit.any())
                share[st - 1] += float(hit.mean()) if len(hit) else 0.0
                lengths[st - 1].append(len(sets))
        c = len(cases)
        for st in range(net.n):
            rows.append({"hand": hand, "fingers": net.n, "dataset": str(dataset), "cases": c, "stage": st + 1,
                         "list": int(np.median(lengths[st])), "in_top10": top[st] / c, "anywhere": anywhere[st] / c,
                         "share": share[st] / c})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_checkpoint_args(ap, max_cases=30)
    args = ap.parse_args()
    rows = [r for ck, ds in checkpoint_pairs(ap, args) for r in recall(ck, ds, args.autoencoder, args.max_cases)]
    table = ["| hand | fingers | dataset | cases | stage | list (median) | a positive in the first 10 | "
             "a positive anywhere | positive share |", "|---|---:|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        table.append(f"| {r['hand']} | {r['fingers']} | {Path(r['dataset']).name} | {r['cases']} | {r['stage']} | "
                     f"{r['list']} | {100 * r['in_top10']:.0f} % | {100 * r['anywhere']:.0f} % | "
                     f"{100 * r['share']:.1f} % |")
    table.append("\nA positive: a set within 5 mm of a stored positive s-prefix (the accuracy benchmark's label "
                 "test). Checkpoints: " + ", ".join(f"`{p}`" for p in args.pssn) + ".")
    md = "\n".join(table)
    publish("label_recall", "Label recall", {"checkpoints": [str(p) for p in args.pssn], "rows": rows}, md)
    print(md)


if __name__ == "__main__":
    main()
