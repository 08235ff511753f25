"""How much rounding a PSSN's weights to float16 (``unigrasp export --weights float16``) moves its ranking.

For each checkpoint and the test cases of a dataset (the accuracy benchmark's cases: verified samples, at
most ``--max-cases`` per hand, the same ones), the last stage's ranked sets of the network as trained and of
the same network with its weights rounded to float16 (:func:`model_export.export.round_to_half`, what a
float16 file computes), and how often the first set, the first ten in order and the first ten as a set are
the same. Where they are the same, every accuracy figure is; where not, only an accuracy run of the rounded
checkpoint says which way it went::

    python -m model_export.recover models pssn_2f.onnx runs/half/pssn-2.pt   # the shipped networks' weights
    python -m model_export.recover models pssn_3f.onnx runs/half/pssn-3.pt
    python benchmarks/half_weights.py --pssn runs/half/pssn-2.pt --dataset data/dataset/cpu \\
        --pssn runs/half/pssn-3.pt --dataset data/dataset/cpu-3f-test
"""

from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.accuracy import TOP, Network, add_checkpoint_args, cases_by_hand, checkpoint_pairs
from benchmarks.common import publish


def agreement(checkpoint: Path, dataset: Path, autoencoder: Path, max_cases: int) -> dict[str, dict[str, Any]]:
    """Per hand: cases, and how many keep their first set, first ten in order, first ten as a set."""
    from model_export.export import round_to_half
    from training.data.samples import load_sample
    from training.train_pssn import hand_features

    full = Network(checkpoint)
    half = copy.copy(full)
    half.model = round_to_half(copy.deepcopy(full.model))
    feature = hand_features(str(autoencoder))
    out: dict[str, dict[str, Any]] = {}
    for hand, cases in cases_by_hand(dataset, "test", full.n, max_cases).items():
        tally = {"cases": 0, "same_first": 0, "same_ten_in_order": 0, "same_ten_as_set": 0}
        for ref in tqdm(cases, desc=f"{full.n} fingers, {hand}"):
            s = load_sample(ref, verified_only=True)
            a = full.stages(s.points, s.normals, feature(ref.hand))[-1][:TOP]
            b = half.stages(s.points, s.normals, feature(ref.hand))[-1][:TOP]
            tally["cases"] += 1
            tally["same_first"] += int(bool(len(a)) and bool(len(b)) and np.array_equal(a[0], b[0]))
            tally["same_ten_in_order"] += int(np.array_equal(a, b))
            tally["same_ten_as_set"] += int({tuple(r) for r in a.tolist()} == {tuple(r) for r in b.tolist()})
        out[hand] = {**tally, "fingers": full.n, "dataset": str(dataset)}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_checkpoint_args(ap, max_cases=200)
    args = ap.parse_args()
    rows: dict[str, dict[str, Any]] = {}
    for ck, ds in checkpoint_pairs(ap, args):
        rows.update(agreement(ck, ds, args.autoencoder, args.max_cases))
    table = ["| hand | fingers | dataset | cases | same first set | same first 10, in order | "
             "same first 10, as a set |", "|---|---:|---|---:|---:|---:|---:|"]
    for hand, r in rows.items():
        c = r["cases"]
        table.append(f"| {hand} | {r['fingers']} | {Path(r['dataset']).name} | {c} | "
                     f"{100 * r['same_first'] / c:.1f} % | {100 * r['same_ten_in_order'] / c:.1f} % | "
                     f"{100 * r['same_ten_as_set'] / c:.1f} % |")
    table.append("\nThe last stage's ranked sets of each network as trained against the same network with its "
                 "weights rounded to float16 (what `unigrasp export --weights float16` ships), on the accuracy "
                 "benchmark's test cases. Where the lists agree every accuracy figure does; where they do not, "
                 "an accuracy run of the rounded checkpoint says which way the difference goes.")
    md = "\n".join(table)
    publish("half_weights", "Float16 weights", {"checkpoints": [str(p) for p in args.pssn], "rows": rows}, md)
    print(md)


if __name__ == "__main__":
    main()
