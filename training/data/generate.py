"""The work of one unit: an object instance's hand-independent data, or one instance x a group of hands.

Every number here is a pure function of the config and the unit (seeds come from a stable hash of the
config seed and the names), so a unit recomputed after a crash writes the same arrays.
"""

from __future__ import annotations

import hashlib
import json
import time
import zlib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from training.data.config import DatasetConfig
from training.data.hands import load_dataset_hand, tip_distance_filter, tip_distance_ranges
from training.data.labels import relaxed_witness, spread_sample, stage_labels
from training.data.shards import SCHEMA_VERSION, Tree, read_shard, shard_problem, write_shard
from unigrasp.constants import N_POINTS, OBJECT_SCALES_M, OBJECT_SEED
from unigrasp.grasp.clearance import clears_support
from unigrasp.grasp.oracle import Cloud, validate

#: The table every object rests on: normal . x = offset (z = 0), the oracle's support plane.
TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)

#: Label sources (pair shards, ``<hand>/source``).
SOURCE_FILTER, SOURCE_ORACLE, SOURCE_RELAXED = 0, 1, 2
#: Where a candidate set comes from (pair shards, ``<hand>/origin``): the instance's heuristic sets, the
#: hand's own proposals, uniformly drawn sets (4 and 5 fingers, beyond the paper's heuristics), the hand's
#: closing sweeps (3 to 5 fingers, :mod:`unigrasp.grasp.closing`; from labels revision 4).
ORIGIN_HEURISTIC, ORIGIN_PROPOSAL, ORIGIN_RANDOM, ORIGIN_SWEEP = 0, 1, 2, 3
#: The hand's own sets: what ``proposal_check_share`` of the oracle's checks go to, and the card's "proposals".
HAND_ORIGINS = (ORIGIN_PROPOSAL, ORIGIN_SWEEP)

_INSTANCE_FIELDS = ("seed", "max_pairs", "max_triplets")
_PAIR_FIELDS = (*_INSTANCE_FIELDS, "checks_per_pair", "valid_cap", "audit_per_pair", "range_samples",
                "range_margin_m", "relax_tol_m", "oracle_batch", "proposals_per_pair", "proposal_check_share",
                "proposal_configs")
#: The revision of the code that labels (oracle, filters, proposals) within a schema: part of every shard's key,
#: so that a build after a change to how sets are labelled recomputes the shards instead of keeping old labels.
#: 2: the table clearance filter, table-aware IK selection, proposals with the out-of-plane test and the table.
#: 3: IK may touch with the pads' distal points where the pad centres would enter the table (valid/pad).
#: 4: the closing sweeps' sets among the hand's own candidates (3 to 5 fingers, origin 3).
#: 5: IK tries the reversed finger orders too (3 to 5 fingers): sets reachable only from the other side of
#: their contacts' plane, above the table, are found.
#: 6: IK may touch with round tips rolled (sphere pads, rounded fingertips: Hand.rolled_frames, valid/pad 2).
#: 7: box pads and edged fingertips tip onto their end edge the same way (pads.rolled_pad_frames' edges).
LABELS_REVISION = 7


def stable_seed(*parts: object) -> int:
    """A 32-bit seed from names and numbers, the same in every process (unlike ``hash``)."""
    return zlib.crc32("/".join(map(str, parts)).encode())


def _key(cfg: DatasetConfig, fields: tuple[str, ...]) -> str:
    ident = {"schema": SCHEMA_VERSION, "L": N_POINTS, **{f: getattr(cfg, f) for f in fields}}
    if fields is _PAIR_FIELDS:
        ident["labels"] = LABELS_REVISION
        if cfg.sweeps_per_pair != 1:  # keyed only when set, so builds from before the field keep their shards
            ident["sweeps_per_pair"] = cfg.sweeps_per_pair
    return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()[:16]


def instance_key(cfg: DatasetConfig) -> str:
    return _key(cfg, _INSTANCE_FIELDS)


def pair_key(cfg: DatasetConfig) -> str:
    return _key(cfg, _PAIR_FIELDS)


@dataclass(frozen=True)
class InstanceUnit:
    split: str
    object_id: str
    scale_index: int
    path: str

    @property
    def instance_id(self) -> str:
        return f"{self.object_id}@{self.scale_index}"


@dataclass(frozen=True)
class PairUnit:
    split: str
    instance_id: str
    group: str
    hands: tuple[str, ...]
    path: str
    instance_path: str


# ---------------------------------------------------------------- instances


def instance_tree(cfg: DatasetConfig, unit: InstanceUnit) -> Tree:
    """Cloud, normals, partial view and force-closure candidate sets of one instance (see shards.py)."""
    from unigrasp.clouds.normals import estimate_normals
    from unigrasp.clouds.objects.instances import object_instance
    from unigrasp.clouds.objects.pose import ObjectDefectError
    from unigrasp.clouds.render import single_view_cloud
    from unigrasp.grasp.force_closure import force_closure, mu_for
    from unigrasp.grasp.heuristics import enumerate_candidates

    t0 = time.perf_counter()
    head: Tree = {"instance_id": unit.instance_id, "object_id": unit.object_id, "scale_index": unit.scale_index,
                  "scale_m": OBJECT_SCALES_M[unit.scale_index], "split": unit.split}
    try:
        inst = object_instance(unit.object_id, unit.scale_index)
        rc = inst.cloud(seed=OBJECT_SEED)
    except ObjectDefectError as e:
        return {**head, "skipped": str(e), "seconds": time.perf_counter() - t0}
    # Everything downstream sees the float32 values that are stored, so re-checking a shard reproduces it.
    points = rc.points.astype(np.float32)
    normals = Cloud(points, rc.normals).normals.astype(np.float32)
    cloud = Cloud(points, normals)
    view = stable_seed(cfg.seed, unit.instance_id, "view")
    sv = single_view_cloud(inst.mesh, azimuth_deg=float(view % 360), seed=view)
    tree: Tree = {
        **head,
        "points": points, "normals": normals, "normals_est": estimate_normals(points).astype(np.float32),
        "partial": {"points": sv.points.astype(np.float32), "normals": sv.normals.astype(np.float32),
                    "normals_est": estimate_normals(sv.points).astype(np.float32)},
        "fc": {},
    }
    for k, cap in ((2, cfg.max_pairs), (3, cfg.max_triplets)):
        seed = stable_seed(cfg.seed, unit.instance_id, k)
        sets = enumerate_candidates(cloud.points, cloud.normals, k, cap, seed=seed)
        ok, q = force_closure(cloud.points[sets], cloud.normals[sets], centroid=cloud.centroid, radius=cloud.radius)
        tree["fc"][f"k{k}"] = {"sets": sets[ok].astype(np.int32), "quality": q[ok].astype(np.float32),
                               "mu": mu_for(k), "n_heuristic": len(sets)}
    tree["seconds"] = time.perf_counter() - t0
    return tree


def run_instance(cfg: DatasetConfig, unit: InstanceUnit) -> dict[str, Any]:
    """Compute and write one instance shard unless a finished one is there. Returns a summary."""
    key = instance_key(cfg)
    if shard_problem(Path(unit.path), "instance", key, {"instance_id": unit.instance_id}) is None:
        return {"unit": unit.path, "done_before": True}
    tree = instance_tree(cfg, unit)
    write_shard(Path(unit.path), "instance", key, tree)
    return {"unit": unit.path, "done_before": False, "seconds": tree["seconds"], "skipped": "skipped" in tree}


# ---------------------------------------------------------------- (instance, hand)


@lru_cache(maxsize=64)
def _ranges(name: str, n: int, margin: float) -> np.ndarray:
    return tip_distance_ranges(load_dataset_hand(name), n=n, margin=margin)


def _check(hand: Any, cloud: Cloud, sets: np.ndarray, batch: int, seed: int
           ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Oracle verdicts (B,) of sets (B, k) in batches, and IK solutions (R, t, x, assignment, residual, pad),
    (B, ...); ``pad`` which pad points touch (unigrasp.grasp.ik.IKResult.pad: 1 distal, 2 rolled)."""
    B, d, k = len(sets), hand.dof, hand.n_fingers
    valid = np.zeros(B, dtype=bool)
    sol = {"R": np.zeros((B, 3, 3)), "t": np.zeros((B, 3)), "x": np.zeros((B, d)),
           "assignment": np.zeros((B, k), np.int32), "residual": np.full(B, np.inf), "pad": np.zeros(B, np.uint8)}
    for s in range(0, B, batch):
        v = validate(hand, cloud, sets[s:s + batch], support_plane=TABLE, seed=seed)
        valid[s:s + batch] = v.valid
        if v.ik is not None:
            rows = s + v.ik_index
            for name in sol:
                sol[name][rows] = getattr(v.ik, name)
    return valid, sol


def hand_candidates(inst: Tree, hand: Any, k: int, cfg: DatasetConfig, seed: int
                    ) -> tuple[np.ndarray, Tree]:
    """All candidate sets of one (instance, hand) (M + N, k): the instance's heuristic sets (M, sorted rows of
    ``fc/k<k>/sets``; none for 4 and 5 fingers) then the hand's own sets in force closure that are not among
    them (N): for 3 to 5 fingers the sets of its ``cfg.sweeps_per_pair`` closing sweeps (the baseline's, finger
    order, first: where a sweep and a proposal give one point set it counts as the sweep's), its proposals
    (finger order) and, for 4 and 5
    fingers, uniformly drawn sets (``max_triplets`` draws). Returns the rows and the ``extra`` subtree that
    stores the N (sets, quality, origin)."""
    from unigrasp.grasp.baseline import draw_sets
    from unigrasp.grasp.closing import MAX_FINGERS as SWEEP_MAX
    from unigrasp.grasp.closing import MIN_FINGERS as SWEEP_MIN
    from unigrasp.grasp.closing import closing_sets
    from unigrasp.grasp.force_closure import force_closure
    from unigrasp.grasp.proposals import propose

    cloud = Cloud(inst["points"], inst["normals"])
    key = f"k{k}"
    heur = np.asarray(inst["fc"][key]["sets"] if key in inst["fc"] else np.zeros((0, k)), dtype=np.int64)
    heur = heur.reshape(-1, k)
    prop = (propose(hand, cloud.points, cloud.normals, seed=seed, max_sets=cfg.proposals_per_pair,
                    configs=cfg.proposal_configs, support_plane=TABLE)
            if cfg.proposals_per_pair else np.zeros((0, k), np.int64))
    # 4 and 5 fingers: no heuristic sets (the paper has none), uniformly drawn ones instead, as the baseline
    drawn = (draw_sets(len(cloud.points), k, cfg.max_triplets, stable_seed(seed, "random")) if key not in inst["fc"]
             else np.zeros((0, k), np.int64))
    # the first sweep's seed as before the field existed; the others their own
    swept = (np.concatenate([closing_sets(hand, cloud.points, cloud.normals, support_plane=TABLE,
                                          seed=stable_seed(seed, "sweeps", *([r] if r else [])))
                             for r in range(cfg.sweeps_per_pair)])
             if SWEEP_MIN <= k <= SWEEP_MAX else np.zeros((0, k), np.int64))
    sets = np.concatenate([swept.reshape(-1, k), prop.reshape(-1, k), drawn.reshape(-1, k)]).astype(np.int64)
    origin = np.r_[np.full(len(swept), ORIGIN_SWEEP, np.uint8), np.full(len(prop), ORIGIN_PROPOSAL, np.uint8),
                   np.full(len(drawn), ORIGIN_RANDOM, np.uint8)]
    q = np.zeros(0)
    if len(sets):
        ok, q = force_closure(cloud.points[sets], cloud.normals[sets], centroid=cloud.centroid, radius=cloud.radius)
        sets, q, origin = sets[ok], q[ok], origin[ok]
        L = len(cloud.points)

        def code(a: np.ndarray) -> np.ndarray:
            return np.ravel_multi_index(np.sort(a, axis=1).T, (L,) * k) if len(a) else np.zeros(0, np.int64)

        c = code(sets)
        _, first = np.unique(c, return_index=True)  # the first of each point set: sweeps, proposals, draws
        new = np.zeros(len(sets), dtype=bool)
        new[first] = True
        new &= ~np.isin(c, code(heur))  # a proposal that is a heuristic row is labelled there
        sets, q, origin = sets[new], q[new], origin[new]
    extra = {"sets": sets.astype(np.int32).reshape(-1, k), "quality": q.astype(np.float32), "origin": origin}
    return np.concatenate([heur, sets.reshape(-1, k)]), extra


def _choose_checks(rng: np.random.Generator, passing: np.ndarray, origin: np.ndarray, n: int, share: float
                   ) -> np.ndarray:
    """n of the passing rows for the oracle, sorted: up to ``share`` of them among the hand's own sets
    (HAND_ORIGINS), the rest among the other rows (either side fills what the other cannot)."""
    own = np.isin(origin[passing], HAND_ORIGINS)
    prop, other = passing[own], passing[~own]
    n = min(n, len(passing))
    n_prop = min(len(prop), max(round(share * n), n - len(other)))
    return np.sort(np.concatenate([rng.choice(prop, n_prop, replace=False),
                                   rng.choice(other, n - n_prop, replace=False)]))


def hand_tree(cfg: DatasetConfig, inst: Tree, name: str) -> Tree:
    """Labels of one (instance, hand): candidates (heuristic + proposals), filter, oracle on a sample, spread
    valid sets, relaxation, audit (schema 2, see shards.py)."""
    t0 = time.perf_counter()
    hand = load_dataset_hand(name)
    k = hand.n_fingers
    ranges = _ranges(name, cfg.range_samples, cfg.range_margin_m)
    cloud = Cloud(inst["points"], inst["normals"])
    seed = stable_seed(cfg.seed, inst["instance_id"], name)
    sets, extra = hand_candidates(inst, hand, k, cfg, stable_seed(seed, "proposals"))
    n_heur = len(sets) - len(extra["sets"])
    origin = np.r_[np.full(n_heur, ORIGIN_HEURISTIC, np.uint8), extra.pop("origin")]
    P = cloud.points[sets]
    passing = (np.flatnonzero(tip_distance_filter(ranges, P)
                              & clears_support(hand, cloud.points, cloud.normals, sets, TABLE))
               if len(sets) else np.zeros(0, np.int64))
    rng = np.random.default_rng(seed)
    check = _choose_checks(rng, passing, origin, cfg.checks_per_pair, cfg.proposal_check_share)
    valid, sol = _check(hand, cloud, sets[check], cfg.oracle_batch, seed)
    valid_rows = check[valid]
    keep = spread_sample(P[valid_rows], cfg.valid_cap)
    stored = valid_rows[keep]
    label = np.zeros(len(sets), np.uint8)
    source = np.full(len(sets), SOURCE_FILTER, np.uint8)
    label[check], source[check] = valid, SOURCE_ORACLE
    unchecked = np.setdiff1d(passing, check)
    witness = relaxed_witness(P[unchecked], P[stored], cfg.relax_tol_m)
    relaxed = witness >= 0
    label[unchecked], source[unchecked] = relaxed, SOURCE_RELAXED
    # Audit: re-check unchecked sets with the oracle, half of them among the relaxation's positives.
    pos, neg = unchecked[relaxed], unchecked[~relaxed]
    n_pos = min(len(pos), cfg.audit_per_pair // 2)
    n_neg = min(len(neg), cfg.audit_per_pair - n_pos)
    audit = np.sort(np.concatenate([rng.choice(pos, n_pos, replace=False), rng.choice(neg, n_neg, replace=False)]))
    audit_ok, _ = _check(hand, cloud, sets[audit], cfg.oracle_batch, stable_seed(seed, "audit"))
    is_prop = np.isin(origin[check], HAND_ORIGINS)
    return {
        "k": k, "dof": hand.dof, "oracle_seed": seed,
        "n_candidates": len(sets), "n_heuristic": n_heur, "n_proposals": int(np.isin(origin, HAND_ORIGINS).sum()),
        "n_sweeps": int((origin == ORIGIN_SWEEP).sum()),
        "n_valid_checked_sweeps": int(valid[origin[check] == ORIGIN_SWEEP].sum()),
        "n_filter_pass": len(passing), "n_checked": len(check), "n_checked_proposals": int(is_prop.sum()),
        "n_valid_checked": int(valid.sum()), "n_valid_checked_proposals": int(valid[is_prop].sum()),
        "n_stored": len(stored), "n_relaxed": len(unchecked), "n_relaxed_positive": int(relaxed.sum()),
        "extra": extra, "origin": origin, "label": label, "source": source,
        "verified": (source == SOURCE_ORACLE).astype(np.uint8), "ranges": ranges,
        "valid": {"rows": stored.astype(np.int32), "sets": sets[stored].astype(np.int32),
                  **{n: v[valid][keep] for n, v in sol.items()}},
        "relaxed_positive": {"rows": pos.astype(np.int32), "witness": witness[relaxed].astype(np.int32)},
        **stage_labels(sets[label == 1].reshape(-1, k), len(cloud.points)),
        "audit": {"rows": audit.astype(np.int32), "oracle": audit_ok.astype(np.uint8)},
        "seconds": time.perf_counter() - t0,
    }


def run_pairs(cfg: DatasetConfig, unit: PairUnit) -> dict[str, Any]:
    """Compute and write one pair shard (an instance x a group of hands) unless a finished one is there."""
    key = pair_key(cfg)
    expect = {"instance_id": unit.instance_id, "hands": list(unit.hands)}
    if shard_problem(Path(unit.path), "pair", key, expect) is None:
        return {"unit": unit.path, "done_before": True}
    t0 = time.perf_counter()
    inst = read_shard(Path(unit.instance_path))
    tree: Tree = {"instance_id": unit.instance_id, "hands": list(unit.hands), "split": unit.split}
    n_checked = 0
    if "skipped" in inst:
        tree["skipped"] = inst["skipped"]
    else:
        for name in unit.hands:
            tree[name] = hand_tree(cfg, inst, name)
            n_checked += tree[name]["n_checked"]
    tree["seconds"] = time.perf_counter() - t0
    write_shard(Path(unit.path), "pair", key, tree)
    return {"unit": unit.path, "done_before": False, "seconds": tree["seconds"], "n_checked": n_checked}
