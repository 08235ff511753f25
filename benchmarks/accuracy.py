"""PSSN accuracy in the form of the paper's table (section V): Top1 and Top10 after each stage, Neighbor,
for every training hand (T rows), every held-out hand (U rows) and the analytic baseline (B rows) on the
same cases; and the swap test (one hand's feature, another hand's grasps).

    python benchmarks/accuracy.py --dataset data/dataset/cpu --autoencoder runs/autoencoder/last.pt \
        --pssn runs/pssn-2/stage2/last.pt --pssn runs/pssn-3/stage3/last.pt [--max-cases 30] [--results]

A case is one (object instance, hand) of the dataset's split with at least one oracle-verified valid set
(the sets the network is trained on). What counts as a hit:

- last stage (whole contact sets): the oracle itself (force closure, IK to within the 5 mm contact
  tolerance, collision free against the support plane) on the network's ranked sets, so a hit is a grasp
  the robot can execute, not a label match. ``label`` columns also give the paper's own test: within 5 mm
  (every contact) of a stored oracle-verified valid set.
- earlier stages (points, pairs): within 5 mm of a member (point, pair) of a stored valid set: a partial
  set has no grasp of its own to check.
- Neighbor: every contact set whose points lie within 5 mm of the top-1 set's points (up to
  ``--neighbors`` of them drawn), checked by the oracle: the share that is valid.
- B rows: the baseline's ranking (heuristics and the hand's proposals in force closure, by quality, as the
  service's ``method=baseline``; the hand's own sets taken from above the table from PLANE_AWARE_FINGERS
  fingers on, as there) on the same cases, checked by the same oracle.
- swap: the cases of hand G2 ranked with the feature of G1 and checked for G2 (G1/G2), beside G2/G2.
- T+shape, U+shape, B+shape (3 fingers): the same ranked lists (the network's last stage, the baseline's first
  SHAPE_LIST sets) with the sets the hand's fingertips can take first (``unigrasp.grasp.reach.shape_order``,
  what the service's network ranker does), checked by the same oracle.
- B+net (3 fingers on): the baseline's ranking with its first NETWORK_ORDER_HEAD sets in force closure in the
  order of the network's stage-1 point scores summed over each set (``unigrasp.grasp.baseline.by_point_scores``):
  what the service verifies after the network's list, from NETWORK_ORDER_FINGERS fingers on; B+net+shape (3
  fingers): that list's first SHAPE_LIST sets in shape order.
- T+served, U+served (3 fingers on): the sets the service verifies first for ``method=pssn``, in its order
  (:func:`served_first`): the network's list as its ranker leaves it (3 fingers: the hand's shape order, the
  sets that do not fit dropped), then the baseline's ranking that follows it (``AfterNetwork``), each part's
  sets in force closure and clear of the table, as the verifier takes them.

The network runs in PyTorch from the checkpoints; `unigrasp export` checks that ONNX Runtime gives the
same scores (1e-4) and top-10 sets, so the shipped graphs rank as measured here.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import RESULTS, write_json, write_section
from unigrasp.constants import CONTACT_TOL_M

#: The paper's Table (Top1 on the test split, last stage) for the hands it names.
PAPER = {"T sawyer": 92.8, "T franka": 83.7, "T kinova-3f": 77.1, "T robotiq-3f": 86.9, "T barrett": 89.6,
         "U sawyer": 86.6, "U robotiq-2f": 75.8}
TOP = 10
#: Sets of the baseline's ranking put in shape order for its B+shape rows (the network's list is K = 256 long).
SHAPE_LIST = 256
SEEN_TOP1, SEEN_TOP10, UNSEEN_TOP1 = 0.90, 0.98, 0.80  # the targets


def set_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a (n, 3) one set's points, b (P, n, 3) sets -> (P,) the largest member distance under the best
    pairing of members (sets are unordered; n <= 5, so every permutation is tried)."""
    n = a.shape[0]
    best = np.full(len(b), np.inf)
    for perm in itertools.permutations(range(n)):
        best = np.minimum(best, np.linalg.norm(b[:, list(perm)] - a[None], axis=-1).max(axis=1))
    return best


def label_hits(points: np.ndarray, sets: np.ndarray, positives: np.ndarray) -> np.ndarray:
    """(S,) whether each predicted set (S, n) lies within 5 mm of some positive (P, n) of the labels."""
    if not len(positives) or not len(sets):
        return np.zeros(len(sets), dtype=bool)
    if sets.shape[1] == 1:
        tree = cKDTree(points[positives[:, 0]])
        return tree.query(points[sets[:, 0]])[0] <= CONTACT_TOL_M
    pos = points[positives]
    return np.array([bool((set_distance(points[s], pos) <= CONTACT_TOL_M).any()) for s in sets])


def neighbour_sets(points: np.ndarray, top: np.ndarray, cap: int, rng: np.random.Generator) -> np.ndarray:
    """Up to ``cap`` distinct sets whose i-th point lies within 5 mm of top[i] (the top set itself included)."""
    tree = cKDTree(points)
    near = [np.asarray(tree.query_ball_point(points[i], CONTACT_TOL_M), dtype=np.int64) for i in top]
    total = int(np.prod([len(x) for x in near]))
    if total <= cap:
        combos = np.array(list(itertools.product(*near)), dtype=np.int64)
    else:
        combos = np.stack([rng.choice(x, size=cap * 2) for x in near], axis=1)
    combos = combos[(np.diff(np.sort(combos, axis=1), axis=1) > 0).all(axis=1)]
    _, first = np.unique(np.sort(combos, axis=1), axis=0, return_index=True)
    return combos[np.sort(first)][:cap]


@dataclass
class Tally:
    """Hits per column over the cases of one row."""

    cases: int = 0
    hits: dict[str, int] = field(default_factory=dict)
    neighbor: list[float] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)

    def add(self, key: str, hit: bool) -> None:
        self.hits[key] = self.hits.get(key, 0) + int(hit)

    def case(self, n: int, hit: np.ndarray) -> None:
        """One more case whose last-stage (stage n) top sets the oracle judged ``hit`` (best first)."""
        self.cases += 1
        self.add(f"s{n}_top1", bool(hit[:1].any()))
        self.add(f"s{n}_top10", bool(hit.any()))

    def rate(self, key: str) -> float | None:
        return self.hits[key] / self.cases if self.cases and key in self.hits else None

    def as_dict(self) -> dict[str, Any]:
        return {"cases": self.cases, "rates": {k: self.rate(k) for k in sorted(self.hits)},
                "neighbor": float(np.mean(self.neighbor)) if self.neighbor else None,
                "median_s": float(np.median(self.seconds)) if self.seconds else None}


class Network:
    """A PSSN checkpoint in PyTorch with every stage's ranked sets."""

    def __init__(self, path: Path) -> None:
        import torch

        from training.loop import load_checkpoint
        from training.models.config import PSSNConfig
        from training.models.pssn import PSSN

        ck = load_checkpoint(path, "pssn")
        self.model = PSSN(PSSNConfig(**ck.config["model"])).eval()
        self.model.load_state_dict(ck.model)
        self.n = self.model.cfg.n_fingers
        self.torch = torch

    def stages(self, points: np.ndarray, normals: np.ndarray, feature: np.ndarray) -> list[np.ndarray]:
        """Per stage s = 1..N the ranked sets (K_s', s) that passed the masks, best first."""
        return self.run(points, normals, feature)[0]

    def run(self, points: np.ndarray, normals: np.ndarray, feature: np.ndarray
            ) -> tuple[list[np.ndarray], np.ndarray]:
        """:meth:`stages` and stage 1's logit per point (L,), the graph's ``point_scores``."""
        from model_export.graphs import model_args
        from unigrasp.inference.network_io import MASKED_BELOW, network_inputs

        cfg = self.model.cfg
        pts, centres, hand, nrm = model_args(network_inputs(points, feature, cfg.encoder.npoints,
                                                            normals if cfg.normals_input else None))
        with self.torch.no_grad():
            out = self.model(pts, centres, hand, normals=nrm)
        ranked = [out["s1"][0].numpy()[:, None]]
        for s in range(2, self.n + 1):
            sets, scores = out[f"sets{s}"][0].numpy(), out[f"scores{s}"][0].numpy()
            ranked.append(sets[scores > MASKED_BELOW])
        return ranked, out["logits1"][0].numpy()


def pick_cases(refs: list[Any], max_cases: int) -> list[Any]:
    """At most ``max_cases`` of one hand's samples, the same ones for every model measured (seeded, in order)."""
    pick = np.random.default_rng(0).permutation(len(refs))[:max_cases]
    return [refs[i] for i in sorted(pick)]


def cases_by_hand(dataset: str | Path, split: str, n: int, max_cases: int) -> dict[str, list[Any]]:
    """The verified samples of ``n``-finger hands in one split of a dataset, by hand (sorted), at most
    ``max_cases`` each (:func:`pick_cases`): the cases every network benchmark measures."""
    from training.data.samples import index_samples

    by_hand: dict[str, list[Any]] = {}
    for ref in index_samples(str(dataset), split, n, verified_only=True):
        by_hand.setdefault(ref.hand, []).append(ref)
    return {hand: pick_cases(refs, max_cases) for hand, refs in sorted(by_hand.items())}


def add_checkpoint_args(ap: argparse.ArgumentParser, max_cases: int) -> None:
    """--pssn (repeatable) with one --dataset each, --autoencoder, --max-cases: the arguments of the benchmarks
    that compare a network's lists on its test cases (:func:`checkpoint_pairs` reads them)."""
    ap.add_argument("--pssn", type=Path, action="append", required=True, help="a PSSN checkpoint; repeatable")
    ap.add_argument("--dataset", type=Path, action="append", required=True, help="its dataset, one per --pssn")
    ap.add_argument("--autoencoder", type=Path, default=Path("models/gripper_encoder.onnx"))
    ap.add_argument("--max-cases", type=int, default=max_cases, help="cases per hand")


def checkpoint_pairs(ap: argparse.ArgumentParser, args: argparse.Namespace) -> list[tuple[Path, Path]]:
    """(checkpoint, dataset) pairs of :func:`add_checkpoint_args`; one --dataset per --pssn or a usage error."""
    if len(args.pssn) != len(args.dataset):
        ap.error("give one --dataset per --pssn")
    return list(zip(args.pssn, args.dataset, strict=True))


def served_first(prepared: Any, cloud: Any, net_sets: np.ndarray, point_scores: np.ndarray) -> np.ndarray:
    """(M, k) the sets the service verifies first for ``method=pssn`` (3 fingers on), in its order, built with
    the service's own code: the network's list in the hand's shape order with the misfits dropped (as
    ``PSSNRanker``), then ``AfterNetwork``'s first ranking (the baseline's, in the network's point-score order
    and shape order, less the network's sets); of each, the sets in force closure that clear the table."""
    from training.data.generate import TABLE
    from unigrasp.grasp.verify import clears_support
    from unigrasp.inference.predictor import AfterNetwork
    from unigrasp.inference.pssn import PSSNRanker, network_ranking

    hand = prepared.hand
    net = network_ranking(hand, cloud, net_sets, np.zeros(len(net_sets)), shape_order=PSSNRanker.shape_order,
                          drop_misfits=PSSNRanker.drop_misfits)
    after = AfterNetwork(prepared, cloud, seed=0, support_plane=TABLE, point_scores=point_scores).next(net, 0)
    sets = np.concatenate([r.sets[r.fc] for r in (net, after) if r is not None])
    return sets[clears_support(hand, cloud.points, cloud.normals, sets, TABLE)]


def evaluate(args: argparse.Namespace) -> dict[str, Any]:
    from training.data.generate import TABLE
    from training.data.hands import load_dataset_hand
    from training.data.samples import load_sample
    from training.train_pssn import hand_features
    from unigrasp.grasp.baseline import by_point_scores, rank_baseline
    from unigrasp.grasp.oracle import Cloud, validate
    from unigrasp.grasp.reach import FINGERS as SHAPE_FINGERS
    from unigrasp.grasp.reach import shape_order
    from unigrasp.inference.hands import prepare_hand
    from unigrasp.inference.predictor import (
        NETWORK_ORDER_HEAD,
        PLANE_AWARE_FINGERS,
        SERVICE_CANDIDATES,
        SERVICE_CANDIDATES_MANY,
    )

    cfg = json.loads((Path(args.dataset) / "config.json").read_text())
    train_hands, held_hands = set(cfg["train_hands"]), set(cfg["held_out_hands"])
    feature = hand_features(str(args.autoencoder))
    swaps = [tuple(s.split(":")) for s in args.swap]
    rows: dict[str, Tally] = {}
    rng = np.random.default_rng(0)
    prepared: dict[str, Any] = {}  # hand name -> the service's PreparedHand (for the served rows)

    def oracle(hand: Any, cloud: Any, sets: np.ndarray) -> np.ndarray:
        if not len(sets):
            return np.zeros(0, dtype=bool)
        return validate(hand, cloud, sets, support_plane=TABLE, seed=0).valid

    for path in args.pssn:
        net = Network(Path(path))
        n = net.n
        for split in args.splits:
            chosen = []
            for hand_name, rs in cases_by_hand(args.dataset, split, n, args.max_cases).items():
                if split == "train" and hand_name not in train_hands:
                    continue  # procedural grippers: the train split's T rows are the catalog hands
                chosen += rs
            for ref in tqdm(chosen, desc=f"{n} fingers, {split}"):
                s = load_sample(ref, verified_only=True)
                hand = load_dataset_hand(ref.hand)
                cloud = Cloud(s.points.astype(np.float64), s.normals.astype(np.float64))
                kind = "T" if ref.hand in train_hands else "U" if ref.hand in held_hands else "T"
                row = rows.setdefault(f"{n}|{split}|{kind} {ref.hand}", Tally())
                t0 = time.perf_counter()
                ranked, point_scores = net.run(s.points, s.normals, feature(ref.hand))
                row.seconds.append(time.perf_counter() - t0)
                row.cases += 1
                for st, sets in enumerate(ranked, start=1):
                    top = sets[:TOP]
                    if st < n:
                        hit = label_hits(s.points, top, s.positives[st - 1])
                    else:
                        hit = oracle(hand, cloud, top)
                        lab = label_hits(s.points, top, s.positives[n - 1])
                        row.add(f"s{st}_label_top1", bool(lab[:1].any()))
                        row.add(f"s{st}_label_top10", bool(lab.any()))
                    row.add(f"s{st}_top1", bool(hit[:1].any()))
                    row.add(f"s{st}_top10", bool(hit.any()))
                if args.shape_order and n in SHAPE_FINGERS:
                    last = ranked[-1]
                    rows.setdefault(f"{n}|{split}|{kind}+shape {ref.hand}", Tally()).case(
                        n, oracle(hand, cloud, last[shape_order(hand, cloud.points, cloud.normals, last)][:TOP]))
                if len(ranked[-1]):
                    nb = neighbour_sets(s.points, ranked[-1][0], args.neighbors, rng)
                    row.neighbor.append(float(oracle(hand, cloud, nb).mean()))
                else:
                    row.neighbor.append(0.0)
                if split == "test" and not args.no_baseline:
                    b = rows.setdefault(f"{n}|{split}|B {ref.hand}", Tally())
                    t0 = time.perf_counter()
                    k = hand.n_fingers
                    rk = rank_baseline(hand, cloud, seed=0,
                                       max_candidates=SERVICE_CANDIDATES.get(k, SERVICE_CANDIDATES_MANY),
                                       support_plane=TABLE if k >= PLANE_AWARE_FINGERS else None)
                    top = rk.sets[rk.fc][:TOP]
                    b.seconds.append(time.perf_counter() - t0)
                    hit = oracle(hand, cloud, top)
                    b.cases += 1
                    b.add(f"s{n}_top1", bool(hit[:1].any()))
                    b.add(f"s{n}_top10", bool(hit.any()))
                    lab = label_hits(s.points, top, s.positives[n - 1])
                    b.add(f"s{n}_label_top1", bool(lab[:1].any()))
                    b.add(f"s{n}_label_top10", bool(lab.any()))
                    ordered = by_point_scores(rk, point_scores, NETWORK_ORDER_HEAD)
                    if n >= 3:  # the service's fallback after the network's list (from NETWORK_ORDER_FINGERS)
                        rows.setdefault(f"{n}|{split}|B+net {ref.hand}", Tally()).case(
                            n, oracle(hand, cloud, ordered.sets[ordered.fc][:TOP]))
                        if ref.hand not in prepared:
                            prepared[ref.hand] = prepare_hand(hand)
                        served = served_first(prepared[ref.hand], cloud, ranked[-1], point_scores)
                        rows.setdefault(f"{n}|{split}|{kind}+served {ref.hand}", Tally()).case(
                            n, oracle(hand, cloud, served[:TOP]))
                    if args.shape_order and n in SHAPE_FINGERS:
                        for tag, listed in (("B+shape", rk), ("B+net+shape", ordered)):
                            head = listed.sets[listed.fc][:SHAPE_LIST]
                            fit = head[shape_order(hand, cloud.points, cloud.normals, head)]
                            row_of = rows.setdefault(f"{n}|{split}|{tag} {ref.hand}", Tally())
                            row_of.case(n, oracle(hand, cloud, fit[:TOP]))
                for g1, g2 in swaps:
                    if split != "test" or ref.hand != g2:  # G1 may have another finger count: a feature is a feature
                        continue
                    rows.setdefault(f"{n}|{split}|swap {g1}/{g2}", Tally()).case(
                        n, oracle(hand, cloud, net.stages(s.points, s.normals, feature(g1))[-1][:TOP]))
    return {"rows": {k: v.as_dict() for k, v in rows.items()}}


def pct(x: float | None) -> str:
    return "" if x is None else f"{100 * x:.1f}"


def table(result: dict[str, Any]) -> str:
    out = []
    ns = sorted({int(k.split("|")[0]) for k in result["rows"]})
    for n in ns:
        head = ["row", "split", "cases"]
        for s in range(1, n + 1):
            head += [f"stage {s} Top1", f"stage {s} Top10"]
        head += [f"label Top1 (stage {n})", "Neighbor", "ranking s, median"]
        out.append(f"**{n} fingers** (last stage: oracle-verified; earlier stages and 'label': within 5 mm of a "
                   "stored valid set)\n")
        out.append("| " + " | ".join(head) + " |")
        out.append("|" + " --- |" * len(head))
        order = {"T": 0, "U": 1, "B": 2, "s": 3}
        keys = sorted((k for k in result["rows"] if int(k.split("|")[0]) == n),
                      key=lambda k: (k.split("|")[1] != "test", order[k.split("|")[2][0]], k))
        for key in keys:
            r = result["rows"][key]
            _, split, name = key.split("|")
            rates = r["rates"]
            cells = [name, split, str(r["cases"])]
            for s in range(1, n + 1):
                cells += [pct(rates.get(f"s{s}_top1")), pct(rates.get(f"s{s}_top10"))]
            cells += [pct(rates.get(f"s{n}_label_top1")), pct(r["neighbor"]),
                      "" if r["median_s"] is None or name.startswith("swap") else f"{r['median_s']:.2f}"]
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    out.append("The paper's Top1 (test, last stage): " + ", ".join(f"{k} {v}" for k, v in PAPER.items())
               + f". Targets: seen hands Top1 >= {SEEN_TOP1:.0%}, Top10 >= {SEEN_TOP10:.0%}; held-out hands Top1 "
               f">= {UNSEEN_TOP1:.0%}; above the baseline (B) everywhere. Ranking time per case: the network in "
               "PyTorch (B rows: the baseline's ranking).")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", default="data/dataset/cpu")
    ap.add_argument("--autoencoder", default="runs/autoencoder/last.pt")
    ap.add_argument("--pssn", action="append", required=True, help="PSSN checkpoint (last stage); repeatable")
    ap.add_argument("--splits", nargs="+", default=["test", "train"])
    ap.add_argument("--max-cases", type=int, default=30, help="cases per hand and split")
    ap.add_argument("--neighbors", type=int, default=32, help="neighbour sets checked per case")
    ap.add_argument("--swap", nargs="*", default=["robotiq-2f-140:wsg-50", "wsg-50:robotiq-2f-140",
                                                  "robotiq-3f:allegro-3f", "allegro-3f:robotiq-3f",
                                                  "allegro:shadow", "shadow:allegro"],
                    help="G1:G2 pairs: G2's cases ranked with G1's feature")
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--no-shape-order", dest="shape_order", action="store_false",
                    help="leave out the +shape rows (3 fingers: the lists in the hand's shape order)")
    ap.add_argument("--results", action="store_true", help="also write the table to docs/RESULTS.md")
    ap.add_argument("--merge", action="store_true",
                    help="add these rows to results/<name>.json (another finger count measured apart)")
    ap.add_argument("--name", default="accuracy",
                    help="results/<name>.json (another name keeps a candidate's figures apart from the shipped ones)")
    args = ap.parse_args()
    result = evaluate(args)
    config = {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()} | {
        "argv": sys.argv[1:], "rows": sorted(result["rows"])}
    result["runs"] = [config]
    previous = RESULTS / f"{args.name}.json"
    if args.merge and previous.is_file():
        old = json.loads(previous.read_text())
        result["rows"] = {**old.get("rows", {}), **result["rows"]}
        # a run whose every row this one measured again no longer stands behind the file (older runs, which
        # do not list their rows, are kept)
        kept = [r for r in old.get("runs", []) if not set(r.get("rows", [None])) <= set(config["rows"])]
        result["runs"] = [*kept, config]
    print(table(result))
    write_json(args.name, result)
    if args.results:
        commands = "; ".join("python benchmarks/accuracy.py " + " ".join(r["argv"]) for r in result["runs"])
        write_section("PSSN accuracy (the paper's table)", commands, table(result))


if __name__ == "__main__":
    main()
