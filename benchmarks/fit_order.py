"""What the shape fit's distance and the network's rank say about a set, and what each order of the network's list
gives (unigrasp.grasp.reach), on a dataset's test cases with the shipped 3-finger network as the service runs it.

    python benchmarks/fit_order.py [--dataset data/dataset/cpu-3f-test] [--models models] [--cases 40]
        [--head 128] [--hands allegro-3f jaco-3f robotiq-3f shadow-3f] [--png docs/network/fit_order.png]
        [--name fit_order] [--section "Fit order"]

Per case (the first ``--cases`` of each hand's verified test samples, the accuracy benchmark's pick): the ONNX
network's ranked list for the hand's served feature, each set's fit distance (``reach.fit_distance``), and the
oracle (with the table) on

* the first ``--head`` fitting sets in rank order, tallied by fit-distance bucket and by rank bucket: which of the
  two tells a valid set from the others;
* the first 10 sets of four orders of the list: as ranked; fitting first, each part in rank order (the order for a
  hand the samples cover less, coverage below DROP_COVERAGE); by fit distance alone; and by rank fraction + fit
  distance (the order for a covered hand). Top1 / Top10 of each.

Writes results/<name>.json, the section of docs/RESULTS.md and a PNG of the valid rates (another dataset: another
name and section, so that both stay).
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository: benchmarks, service, training

from benchmarks.accuracy import pct, pick_cases
from benchmarks.common import ROOT, publish
from unigrasp.grasp.reach import rank_and_fit

#: Fit-distance buckets (tolerance units: below 1 fits) and rank buckets (positions in the network's list).
DISTANCE_EDGES = (0.0, 0.25, 0.5, 0.75, 1.0)
RANK_EDGES = (0.0, 16.0, 64.0, np.inf)
ORDERS = {"ranked": "as ranked", "fit_first": "fitting first, rank order",
          "distance": "by fit distance", "rank_distance": "rank fraction + fit distance"}
TOP = 10
#: Buckets with fewer sets are left out of the chart (the table has them all).
PLOT_MIN_SETS = 20


def orders(d: np.ndarray) -> dict[str, np.ndarray]:
    """Indices into a ranked list of len(d) sets with fit distances d (inf: no fit), one array per ORDERS key;
    the orders that read the fit leave the misfits out except "fit_first", which puts them after the fits."""
    n = len(d)
    ok = np.flatnonzero(np.isfinite(d))
    return {"ranked": np.arange(n),
            "fit_first": np.concatenate([ok, np.flatnonzero(~np.isfinite(d))]),
            "distance": ok[np.argsort(d[ok], kind="stable")],
            "rank_distance": ok[np.argsort(rank_and_fit(d)[ok], kind="stable")]}  # the order for a covered hand


def bucket_rates(values: np.ndarray, valid: np.ndarray, edges: tuple[float, ...]) -> list[dict[str, Any]]:
    """Per bucket [edges[i], edges[i+1]) of values: how many sets and the share of them valid (None if empty)."""
    out = []
    for lo, hi in itertools.pairwise(edges):
        m = (values >= lo) & (values < hi)
        out.append({"lo": lo, "hi": hi, "sets": int(m.sum()), "valid": float(valid[m].mean()) if m.any() else None})
    return out


def measure(args: argparse.Namespace) -> dict[str, Any]:
    from service.models import load_models
    from training.data.generate import TABLE
    from training.data.hands import load_dataset_hand
    from training.data.samples import index_samples, load_sample
    from unigrasp.grasp.oracle import Cloud, validate
    from unigrasp.grasp.reach import coverage, fit_distance
    from unigrasp.inference.hands import prepare_hand

    models = load_models(args.models)
    ranker = models.rankers["pssn"]
    network = ranker.networks[3]
    refs = index_samples(args.dataset, "test", 3, verified_only=True)
    hands: dict[str, Any] = {}
    for name in args.hands:
        hand = load_dataset_hand(name)
        prepared = prepare_hand(hand, models.embedder)
        cases = pick_cases([r for r in refs if r.hand == name], 200)[: args.cases]
        D, R, V = [], [], []
        hits = {k: [0, 0] for k in ORDERS}
        for ref in tqdm(cases, desc=name):
            s = load_sample(ref, verified_only=True)
            cloud = Cloud(s.points.astype(np.float64), s.normals.astype(np.float64))
            sets, _ = network(cloud.points.astype(np.float32), prepared.embedding, cloud.normals.astype(np.float32))
            d = fit_distance(hand, cloud.points, cloud.normals, sets)
            ways = orders(d)
            head = ways["fit_first"][: min(args.head, int(np.isfinite(d).sum()))]
            wanted = np.unique(np.concatenate([head, *[w[:TOP] for w in ways.values()]]))
            verdict = validate(hand, cloud, sets[wanted], support_plane=TABLE, seed=0).valid if len(wanted) else []
            valid = dict(zip(wanted.tolist(), np.asarray(verdict, dtype=bool).tolist(), strict=True))
            for key, way in ways.items():
                v = [valid[i] for i in way[:TOP].tolist()]
                hits[key][0] += int(bool(v) and v[0])
                hits[key][1] += int(any(v))
            D.append(d[head])
            R.append(head)
            V.append(np.array([valid[i] for i in head.tolist()], dtype=bool))
        d_all, r_all, v_all = (np.concatenate(x) if x else np.zeros(0) for x in (D, R, V))
        hands[name] = {"cases": len(cases), "coverage": coverage(hand),
                       "top": {k: {"top1": h[0] / max(len(cases), 1), "top10": h[1] / max(len(cases), 1)}
                               for k, h in hits.items()},
                       "by_distance": bucket_rates(d_all, v_all.astype(bool), DISTANCE_EDGES),
                       "by_rank": bucket_rates(r_all, v_all.astype(bool), RANK_EDGES)}
    return {"dataset": str(args.dataset), "models": str(args.models), "head": args.head, "hands": hands}


def markdown(result: dict[str, Any]) -> str:
    hands = result["hands"]
    lines = ["| hand (cases, coverage) | " + " | ".join(ORDERS.values()) + " |",
             "| --- |" + " --- |" * len(ORDERS)]
    for name, h in hands.items():
        cells = [f"{pct(h['top'][k]['top1'])} / {pct(h['top'][k]['top10'])}" for k in ORDERS]
        lines.append(f"| {name} ({h['cases']}, {h['coverage']:.2f}) | " + " | ".join(cells) + " |")
    first = next(iter(hands.values()))
    dist_heads = [f"d {b['lo']:g}-{b['hi']:g}" for b in first["by_distance"]]
    rank_heads = [f"rank {b['lo']:g}-{b['hi']:g}".replace("-inf", "+") for b in first["by_rank"]]
    lines += ["", f"Valid share of the first {result['head']} fitting sets per case (sets in the bucket):", "",
              "| hand | " + " | ".join(dist_heads + rank_heads) + " |",
              "| --- |" + " --- |" * (len(dist_heads) + len(rank_heads))]
    for name, h in hands.items():
        cells = [f"{pct(b['valid'])} ({b['sets']})" for b in h["by_distance"] + h["by_rank"]]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def png(result: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for name, h in result["hands"].items():
        for ax, key in zip(axes, ("by_distance", "by_rank"), strict=True):
            xs = np.arange(len(h[key]))
            ys = [np.nan if b["valid"] is None or b["sets"] < PLOT_MIN_SETS else 100 * b["valid"] for b in h[key]]
            ax.plot(xs, ys, marker="o", label=f"{name} (coverage {h['coverage']:.2f})")
    first = next(iter(result["hands"].values()))
    axes[0].set_xticks(range(len(first["by_distance"])),
                       [f"{b['lo']:g}-{b['hi']:g}" for b in first["by_distance"]])
    axes[0].set_xlabel("fit distance (tolerance units)")
    axes[1].set_xticks(range(len(first["by_rank"])),
                       [f"{b['lo']:g}-{b['hi']:g}".replace("-inf", "+") for b in first["by_rank"]])
    axes[1].set_xlabel("rank in the network's list")
    axes[0].set_ylabel("valid sets, % (oracle)")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"The network's fitting sets (first {result['head']} per case): what predicts a valid one "
                 f"(buckets of {PLOT_MIN_SETS}+ sets)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _shown(path: Path) -> str:
    """path relative to the repository where it lies inside it."""
    try:
        return str(path.resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", type=Path, default=ROOT / "data" / "dataset" / "cpu-3f-test")
    ap.add_argument("--models", type=Path, default=ROOT / "models")
    ap.add_argument("--hands", nargs="+", default=["allegro-3f", "jaco-3f", "robotiq-3f", "shadow-3f"])
    ap.add_argument("--cases", type=int, default=40, help="test cases per hand")
    ap.add_argument("--head", type=int, default=128, help="fitting sets per case checked for the bucket rates")
    ap.add_argument("--png", type=Path, default=ROOT / "docs" / "network" / "fit_order.png")
    ap.add_argument("--name", default="fit_order", help="results/<name>.json")
    ap.add_argument("--section", default="Fit order", help="the section of docs/RESULTS.md written")
    args = ap.parse_args()
    result = measure(args)
    table = markdown(result)
    print(table)
    png(result, args.png)
    publish(args.name, args.section, result,
            "Top1 / Top10 (oracle, with the table) of four orders of the shipped 3-finger network's list "
            f"(ONNX, the hand's served feature); the chart is {_shown(args.png)}:\n\n" + table)


if __name__ == "__main__":
    main()
