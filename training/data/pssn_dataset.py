"""The PSSN training set as a torch Dataset: samples from the shards plus each hand's 768-d feature."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from training.data.samples import SampleRef, index_samples, load_sample
from unigrasp.inference.network_io import sample_centres


class PSSNDataset(Dataset[dict[str, object]]):
    """Items: points (L, 3), normals (L, 3), hand (768,), centres (list of (n_l,) int64), positives
    (list per stage of (P, s) int64), negatives ((M, k) int64: the sets the oracle checked and found
    invalid, with verified_only; none otherwise), and the sample's names.

    hand_feature : hand name -> (768,) float32 (computed once per hand by the caller). verified_only : the
    positives are the sets the oracle checked (no relaxation labels), and samples without one are left out.
    rotate_z : each item is the sample turned about the vertical through its centroid by an angle drawn
    from ``seed``'s stream (points and normals; the positives, sets of point indices, stay as they are).
    root : a dataset folder, or several separated by commas (their samples together).
    pads : with ``verified_only``, only the positives of these pad kinds (training.data.samples.pad_kinds),
    and only the samples that have one.
    """

    def __init__(self, root: str | Path, split: str, n_fingers: int, npoints: list[int],
                 hand_feature: Callable[[str], np.ndarray], verified_only: bool = False,
                 rotate_z: bool = False, seed: int = 0, pads: tuple[int, ...] | None = None) -> None:
        if pads is not None and not verified_only:
            raise ValueError("positive_pads filters the oracle-verified positives: set verified_only too")
        self.refs: list[SampleRef] = [ref for r in dataset_roots(root)
                                      for ref in index_samples(r, split, n_fingers, verified_only=verified_only,
                                                               pads=pads)]
        if not self.refs:
            raise ValueError(f"no {n_fingers}-finger samples with positives in {root} ({split})"
                             + (f" of pad kinds {list(pads)}" if pads is not None else ""))
        self.pads = pads
        self.npoints = npoints
        self.hand_feature = hand_feature
        self.verified_only = verified_only
        self.rotate_z = rotate_z
        self.rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return len(self.refs)

    def balanced_weights(self) -> np.ndarray:
        """(len,) draw weights giving each catalog hand, and the procedural grippers together, one equal
        share; each group's samples share it equally."""
        groups = [hand_group(r.hand) for r in self.refs]
        names, index, counts = np.unique(groups, return_inverse=True, return_counts=True)
        return 1.0 / (len(names) * counts[index])

    def __getitem__(self, i: int) -> dict[str, object]:
        s = load_sample(self.refs[i], verified_only=self.verified_only, pads=self.pads)
        points, normals = s.points, s.normals
        if self.rotate_z:
            points, normals = turn_about_z(points, normals, float(self.rng.uniform(0.0, 2.0 * np.pi)))
        return {"points": torch.from_numpy(points), "normals": torch.from_numpy(normals),
                "hand": torch.from_numpy(np.asarray(self.hand_feature(s.ref.hand), dtype=np.float32)),
                "centres": [torch.from_numpy(c) for c in sample_centres(points, self.npoints)],
                "positives": [torch.from_numpy(p) for p in s.positives],
                "negatives": torch.from_numpy(s.negatives),
                "name": f"{s.ref.instance}/{s.ref.hand}"}


def dataset_roots(root: str | Path) -> list[Path]:
    """The dataset folders ``root`` names: one path, or several separated by commas."""
    parts = [p.strip() for p in str(root).split(",")]
    if not all(parts):
        raise ValueError(f"an empty dataset folder in {str(root)!r}: name folders separated by single commas")
    return [Path(p) for p in parts]


def hand_group(hand: str) -> str:
    """The group a hand is balanced in: its own name, or "procedural" for a procedural gripper."""
    return "procedural" if hand.startswith("proc") else hand


def turn_about_z(points: np.ndarray, normals: np.ndarray, angle: float) -> tuple[np.ndarray, np.ndarray]:
    """points and normals (L, 3) turned by ``angle`` about the vertical through the points' centroid."""
    c, s = np.cos(angle), np.sin(angle)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=points.dtype)
    centre = np.array([*points[:, :2].mean(0), 0.0], dtype=points.dtype)
    return ((points - centre) @ R.T + centre).astype(points.dtype), (normals @ R.T).astype(normals.dtype)


def collate(items: list[dict[str, object]]) -> dict[str, object]:
    """Stack the tensors of samples with the same L; positives stay per-sample lists."""
    out: dict[str, object] = {}
    for key in ("points", "normals", "hand"):
        out[key] = torch.stack([it[key] for it in items])  # type: ignore[misc]
    levels = len(items[0]["centres"])  # type: ignore[arg-type]
    out["centres"] = [torch.stack([it["centres"][lv] for it in items]) for lv in range(levels)]  # type: ignore[index]
    out["positives"] = [it["positives"] for it in items]
    out["negatives"] = [it["negatives"] for it in items]
    out["names"] = [it["name"] for it in items]
    return out
