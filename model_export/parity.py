"""ONNX Runtime against PyTorch on fixtures: scores within SCORE_TOL (1e-4) and the same top-10 sets.

Only candidates that passed the masks count: masked sets all share MASKED_LOGIT, so their order is a tie
that either runtime may break its own way. Scores are compared set by set (the same members), not position
by position: near-equal scores at a stage's top-K cut may keep different sets in the two runtimes.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import onnxruntime as ort
import torch

from model_export.graphs import model_args
from training.models.autoencoder import GripperEncoder, HandFeatureModel
from training.models.pssn import PSSN
from unigrasp.inference.network_io import ENCODER_INPUT, MASKED_BELOW

#: The issue's 1e-4. Two earlier 3-finger networks measured 8.2e-4 and 3.5e-3 here, and PyTorch's own float32
#: was as far from a float64 evaluation of the same weights: the feature propagation's inverse-distance
#: weights came from matmul-form squared distances, which cancel at millimetre distances in float32. With
#: the weights from the neighbours' differences (training.models.pointnet2.FeaturePropagation) the same
#: checkpoints measure 2e-5 (scores of order 1-10).
SCORE_TOL = 1e-4
#: Normals are normalised raw outputs: where the raw vector is short the division amplifies rounding.
NORMAL_TOL = 1e-3
TOP = 10


def fixture_clouds(n_points: int = 2048) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Clouds of primitive objects on a table, rendered from 8 views: name -> (points, normals) (L, 3)
    float32, metres, outward normals."""
    import trimesh

    from unigrasp.clouds.render import render_cloud

    shapes = {"box": trimesh.creation.box(extents=(0.05, 0.04, 0.08)),
              "cylinder": trimesh.creation.cylinder(radius=0.03, height=0.10, sections=48),
              "sphere": trimesh.creation.icosphere(subdivisions=3, radius=0.04)}
    out = {}
    for name, mesh in shapes.items():
        mesh.apply_translation([0.0, 0.0, -mesh.bounds[0, 2]])
        c = render_cloud(mesh, n_points, seed=0)
        out[name] = (c.points.astype(np.float32), c.normals.astype(np.float32))
    return out


def session(path: Path, threads: int = 2) -> ort.InferenceSession:
    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    so.log_severity_level = 3  # errors only: the load-time constant-folding notes are not problems
    return ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])


def top_sets(sets: np.ndarray, scores: np.ndarray) -> set[tuple[int, ...]]:
    """The first TOP unmasked sets, each as its sorted members."""
    keep = scores > MASKED_BELOW
    return {tuple(sorted(map(int, s))) for s in sets[keep][:TOP]}


def top_sets_agree(sets: np.ndarray, scores: np.ndarray, ref_sets: np.ndarray, ref_scores: np.ndarray,
                   tol: float = SCORE_TOL) -> bool:
    """The same first TOP sets up to ties: every set the reference scores above its TOP-th score by more than
    ``tol`` is among the first TOP here, and every one of those the reference scores at least its TOP-th less
    ``tol``. Sets whose scores tie at the cut (a stage that does not look at some member scores the sets
    differing only there alike: :mod:`training.grow`) may come in either order."""
    ref = {tuple(sorted(map(int, st))): float(sc) for st, sc in zip(ref_sets, ref_scores, strict=True)
           if sc > MASKED_BELOW}
    mine, theirs = top_sets(sets, scores), top_sets(ref_sets, ref_scores)
    if len(mine) != len(theirs):
        return False
    if not theirs:
        return True
    cut = min(ref[k] for k in theirs)
    return (all(k in mine for k in theirs if ref[k] > cut + tol)
            and all(k in ref and ref[k] >= cut - tol for k in mine))


def same_set_error(sets: np.ndarray, scores: np.ndarray, ref_sets: np.ndarray, ref_scores: np.ndarray) -> float:
    """Largest score difference over the unmasked sets both runtimes kept, each set matched by its members.

    Position by position would compare different sets wherever near-equal scores sit at a stage's top-K cut:
    a rounding difference there keeps another set, and the later stages then score other lists.
    """
    ref = {tuple(sorted(map(int, st))): float(sc) for st, sc in zip(ref_sets, ref_scores, strict=True)
           if sc > MASKED_BELOW}
    diffs = [abs(float(sc) - ref[key]) for st, sc in zip(sets, scores, strict=True)
             if sc > MASKED_BELOW and (key := tuple(sorted(map(int, st)))) in ref]
    return max(diffs, default=0.0)


def pssn_parity(model: PSSN, path: Path, clouds: dict[str, tuple[np.ndarray, np.ndarray]], hand: np.ndarray
                ) -> dict[str, Any]:
    """Run both on every cloud (batch of one) -> {max_score_error, max_normal_error, max_point_score_error,
    top10_equal (exactly), top10_equal_up_to_ties (:func:`top_sets_agree`, what ok asks), unmasked,
    ort_ms, ok}: scores compared where the masks let a set through, normals and point scores everywhere (a
    graph without the point-score output, exported before it existed, has no point error: None)."""
    from unigrasp.inference.network_io import network_inputs

    sess = session(path)
    model.eval()
    errs, nerrs, perrs, same, agree, unmasked, ms = [], [], [], [], [], [], []
    with_normals = model.cfg.normals_input
    for pts, nrm in clouds.values():
        feeds = network_inputs(pts, hand, model.cfg.encoder.npoints, nrm if with_normals else None)
        sets, scores, normals, *rest = sess.run(None, feeds)
        t0 = time.perf_counter()
        sess.run(None, feeds)
        ms.append((time.perf_counter() - t0) * 1e3)
        points, centres, hand_t, normals_t = model_args(feeds)
        with torch.no_grad():
            out = model(points, centres, hand_t, normals=normals_t)
        ref_sets, ref_scores = out["sets"][0].numpy(), out["scores"][0].numpy()
        nerrs.append(float(np.abs(normals[0] - out["normals"][0].numpy()).max()))
        if rest:
            perrs.append(float(np.abs(rest[0][0] - out["logits1"][0].numpy()).max()))
        ok = ref_scores > MASKED_BELOW
        unmasked.append(int(ok.sum()))
        errs.append(same_set_error(sets[0], scores[0], ref_sets, ref_scores))
        same.append(top_sets(sets[0], scores[0]) == top_sets(ref_sets, ref_scores))
        agree.append(top_sets_agree(sets[0], scores[0], ref_sets, ref_scores))
    perr = max(perrs) if perrs else None
    return {"clouds": list(clouds), "max_score_error": max(errs), "max_normal_error": max(nerrs),
            "max_point_score_error": perr, "top10_equal": all(same), "top10_equal_up_to_ties": all(agree),
            "unmasked": unmasked, "ort_ms": ms,
            "ok": max(errs) <= SCORE_TOL and max(nerrs) <= NORMAL_TOL and (perr is None or perr <= SCORE_TOL)
            and all(agree)}


def encoder_parity(encoder: GripperEncoder, path: Path, clouds: np.ndarray) -> dict[str, Any]:
    """clouds : (C, L, 3) of one hand -> {max_error, ok}."""
    got = session(path).run(None, {ENCODER_INPUT: clouds.astype(np.float32)})[0]
    with torch.no_grad():
        ref = HandFeatureModel(encoder).eval()(torch.from_numpy(clouds.astype(np.float32))).numpy()
    err = float(np.abs(got - ref).max())
    return {"max_error": err, "ok": err <= SCORE_TOL, "shape": list(got.shape)}
