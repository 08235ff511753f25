"""Which of the oracle's tests a network's first sets fail, per hand: force closure, IK, collision.

For each test case (as benchmarks/accuracy.py picks them) the PSSN checkpoint's first ``--top`` sets of its
last stage go to the oracle; this reports, per hand, the share of those sets in force closure, reached by the
IK, reached without collision, and valid::

    python benchmarks/top_verdicts.py --pssn runs/s18/cap8/stage3/last.pt --hands jaco-3f robotiq-3f --results
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.accuracy import Network, pick_cases
from benchmarks.common import publish


def measure(pssn: str, dataset: str, split: str, hands: list[str], top: int, max_cases: int,
            autoencoder: str) -> dict[str, object]:
    from training.data.generate import TABLE
    from training.data.hands import load_dataset_hand
    from training.data.samples import index_samples, load_sample
    from training.train_pssn import hand_features
    from unigrasp.grasp.oracle import Cloud, validate

    net = Network(Path(pssn))
    feature = hand_features(autoencoder)
    refs = index_samples(dataset, split, net.n, verified_only=True)
    rows = []
    for name in hands:
        mine = pick_cases([r for r in refs if r.hand == name], max_cases)
        if not mine:
            raise ValueError(f"no {net.n}-finger {split} case of {name} in {dataset}")
        hand = load_dataset_hand(name)
        tests = []
        for ref in mine:
            s = load_sample(ref, verified_only=True)
            sets = net.stages(s.points, s.normals, feature(name))[-1][:top]
            v = validate(hand, Cloud(s.points.astype(np.float64), s.normals.astype(np.float64)), sets,
                         support_plane=TABLE, seed=0)
            tests.append([v.force_closure.mean(), v.ik_success.mean(), (v.ik_success & v.collision_free).mean(),
                          v.valid.mean()])
        fc, ik, free, valid = np.mean(tests, axis=0)
        rows.append({"hand": name, "cases": len(mine), "force_closure": float(fc), "ik": float(ik),
                     "ik_collision_free": float(free), "valid": float(valid)})
    return {"pssn": pssn, "dataset": dataset, "split": split, "top": top, "rows": rows}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pssn", required=True)
    ap.add_argument("--dataset", default="data/dataset/cpu")
    ap.add_argument("--split", default="test")
    ap.add_argument("--hands", nargs="+", required=True)
    ap.add_argument("--top", type=int, default=10)
    ap.add_argument("--max-cases", type=int, default=30, help="cases per hand (accuracy.py's default)")
    ap.add_argument("--autoencoder", default="models/gripper_encoder.onnx")
    ap.add_argument("--results", action="store_true", help="write results/top_verdicts.json and docs/RESULTS.md")
    args = ap.parse_args()
    r = measure(args.pssn, args.dataset, args.split, args.hands, args.top, args.max_cases, args.autoencoder)
    lines = [f"| hand | cases | first {args.top}: in force closure | IK reaches | reaches without collision "
             "| valid |", "|---|---|---|---|---|---|"]
    for row in r["rows"]:  # type: ignore[attr-defined]
        lines.append(f"| {row['hand']} | {row['cases']} | {row['force_closure']:.0%} | {row['ik']:.0%} "
                     f"| {row['ik_collision_free']:.0%} | {row['valid']:.0%} |")
    table = "\n".join(lines)
    print(table)
    if args.results:
        publish("top_verdicts", "Top verdicts", r, table)


if __name__ == "__main__":
    main()
