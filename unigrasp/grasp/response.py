"""Grasps in the response form of API.md, so that anything outside the project can check them.

Units are metres and radians; poses are in the cloud's frame; quaternions are [x, y, z, w].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from unigrasp.hands.model.hand import Hand


@dataclass
class Grasp:
    """One grasp: IK-verified, or (``R is None``) a ranked contact set returned without IK.

    indices : (k,) cloud indices of the contacts, in finger order (finger i touches indices[i]);
    R : (3, 3), t : (3,) hand root pose; x : (d,) independent joint values; ik_error_m : the IK residual;
    pads : (k, 3) the point of each finger's tip link (its frame) that touches its contact: the contact
    offset, the pad's distal point (:attr:`Hand.distal_offsets`) or the rolled tip's point
    (:attr:`Hand.rolled_frames`); None without IK, or when unknown
    (then the contact offsets). source : the ranker whose set it is ("pssn", "baseline"; "" when not told).
    """

    indices: np.ndarray
    R: np.ndarray | None
    t: np.ndarray | None
    x: np.ndarray | None
    quality: float
    score: float
    ik_error_m: float | None
    pads: np.ndarray | None = None
    source: str = ""


def grasp_json(hand: Hand, points: np.ndarray, normals: np.ndarray, g: Grasp, rank: int) -> dict[str, Any]:
    """One grasp as the API's JSON object."""
    posed = g.R is not None and g.t is not None and g.x is not None
    pads = (g.pads if g.pads is not None else hand.tip_offsets) if posed else None
    contacts = [
        {"finger": f.name, "index": int(i), "point": [float(v) for v in points[i]],
         "normal": [float(v) for v in normals[i]],
         "pad_offset": None if pads is None else [float(v) for v in pads[f_i]]}
        for f_i, (f, i) in enumerate(zip(hand.fingers, g.indices, strict=True))
    ]
    out: dict[str, Any] = {"rank": rank, "score": float(g.score), "quality": float(g.quality), "contacts": contacts,
                           "hand_pose": None, "joint_positions": None, "approach": None, "ik_error_mm": None,
                           "source": g.source or None}
    if g.R is not None and g.t is not None and g.x is not None:
        quat = Rotation.from_matrix(g.R).as_quat()  # scalar last: [x, y, z, w]
        out["hand_pose"] = {"position": [float(v) for v in g.t], "orientation": [float(v) for v in quat]}
        out["joint_positions"] = hand.joint_positions(g.x)
        out["approach"] = [float(v) for v in g.R @ hand.approach]
        out["ik_error_mm"] = None if g.ik_error_m is None else float(g.ik_error_m * 1e3)
    return out


def response_json(hand: Hand, hand_id: str, points: np.ndarray, normals: np.ndarray, grasps: list[Grasp],
                  candidates_evaluated: int, timing_ms: dict[str, float], model: dict[str, str],
                  stats: dict[str, int | bool] | None = None) -> dict[str, Any]:
    """The whole ``POST /v1/hands/{id}/grasps`` response body (``stats`` as API.md, when known)."""
    body: dict[str, Any] = {
        "hand_id": hand_id,
        "model": model,
        "grasps": [grasp_json(hand, points, normals, g, r + 1) for r, g in enumerate(grasps)],
        "candidates_evaluated": int(candidates_evaluated),
    }
    if stats is not None:
        body["stats"] = stats
    body["timing_ms"] = {k: round(float(v), 3) for k, v in timing_ms.items()}
    return body


def pose_from_json(pose: dict[str, list[float]]) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) from an API ``hand_pose`` object."""
    return Rotation.from_quat(pose["orientation"]).as_matrix(), np.asarray(pose["position"], dtype=float)
