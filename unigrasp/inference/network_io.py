"""The contract of the exported PSSN network, shared by training, export and serving (no torch here).

Inputs: ``points`` (B, L, 3) float32 metres, ``hand`` (B, 768) float32, ``point_normals`` (B, L, 3) float32
unit outward normals (only a network trained with ``normals_input`` has this input), and ``centres1`` ..
``centresN`` (B, npoints[l]) int64, the farthest-point samples of each set-abstraction level as indices
into the level below (computed here, outside the graph: see training/models/pointnet2.py for why).
Outputs: ``sets`` (B, K, n) int64 cloud indices best first, ``scores`` (B, K) float32 logits
(:data:`MASKED_LOGIT` where a set failed the masks), ``normals`` (B, L, 3) float32 predicted normals and
``point_scores`` (B, L) float32, stage 1's logit of every point (graphs exported before session 28 lack it).
"""

from __future__ import annotations

import numpy as np

from unigrasp.clouds.fps import farthest_point_sample

#: The logit a masked candidate gets before top-k; anything at or below MASKED_BELOW is not a candidate.
MASKED_LOGIT = -1.0e9
MASKED_BELOW = -1.0e8

#: The gripper encoder's input and output names.
ENCODER_INPUT = "clouds"
ENCODER_OUTPUT = "feature"

#: Stage 1's logit per point: how much the network would start a set there (:data:`OUTPUTS`' last).
POINT_SCORES_OUTPUT = "point_scores"
OUTPUTS = ("sets", "scores", "normals", POINT_SCORES_OUTPUT)
#: The input of the cloud's normals (ONNX names are unique across inputs and outputs: not "normals").
NORMALS_INPUT = "point_normals"


def centre_names(levels: int) -> list[str]:
    """Names of the FPS index inputs, coarser and coarser: centres1 .. centres<levels>."""
    return [f"centres{i + 1}" for i in range(levels)]


def input_names(levels: int, normals: bool = False) -> list[str]:
    """The graph's inputs in order; ``normals``: a network that takes the cloud's normals (after hand)."""
    return ["points", "hand", *([NORMALS_INPUT] if normals else []), *centre_names(levels)]


def sample_centres(points: np.ndarray, npoints: list[int]) -> list[np.ndarray]:
    """FPS indices of every set-abstraction level.

    points : (L, 3) -> one (npoints[l],) int64 array per level, indices into the previous level's points
    (level 0 = the cloud). A level asking for more points than the one below has is filled by repeating
    indices (duplicates change neither a max-pool nor an interpolation).
    """
    out, xyz = [], np.asarray(points, dtype=np.float64)
    for n in npoints:
        take = min(n, len(xyz))
        idx = farthest_point_sample(xyz, take)
        if take < n:
            idx = np.resize(idx, n)
        out.append(idx.astype(np.int64))
        xyz = xyz[idx]
    return out


def network_inputs(points: np.ndarray, hand: np.ndarray, npoints: list[int], normals: np.ndarray | None = None
                   ) -> dict[str, np.ndarray]:
    """The feeds of one cloud (batch of one): points (L, 3), hand (768,), normals (L, 3) for a network that
    takes them -> {name: array}."""
    feeds = {"points": np.asarray(points, dtype=np.float32)[None],
             "hand": np.asarray(hand, dtype=np.float32).reshape(1, -1)}
    if normals is not None:
        feeds[NORMALS_INPUT] = np.asarray(normals, dtype=np.float32)[None]
    for name, idx in zip(centre_names(len(npoints)), sample_centres(points, npoints), strict=True):
        feeds[name] = idx[None]
    return feeds
