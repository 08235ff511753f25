"""Hands of the dataset by name, and the cheap hand-specific filter run before the oracle.

The filter: a contact set can only be reached if, under some finger-to-contact assignment the IK
tries, every pairwise contact distance lies in the range of the matching fingertip distance over the
hand's configuration space. The ranges are sampled (the central and boundary configurations plus
``n`` uniform random ones) and widened by a margin (2 x 5 mm by default: each tip may miss its
contact by the IK tolerance), so the filter rejects only sets the oracle would reject too.
"""

from __future__ import annotations

import re
from functools import lru_cache

import numpy as np

from unigrasp.constants import HAND_SEED
from unigrasp.grasp.ik import assignments
from unigrasp.hands.model.hand import Hand

_PROCEDURAL = re.compile(r"^proc(\d*)_(\d+)$")


def procedural_names(count: int, stream: int = 0) -> list[str]:
    """Names of procedural grippers 0 .. count - 1 of a stream (``proc_00042``)."""
    from unigrasp.hands.sources.procedural import gripper_name

    return [gripper_name(i, stream) for i in range(count)]


def procedural_fingers(name: str) -> int:
    """The finger count of a procedural gripper by its name, from its drawn spec (no URDF, no meshes)."""
    from unigrasp.hands.sources.procedural import sample_spec

    ident = procedural_id(name)
    if ident is None:
        raise ValueError(f"{name!r} is not a procedural gripper's name")
    return len(sample_spec(*ident).fingers)


def procedural_id(name: str) -> tuple[int, int] | None:
    """(seed, stream) of a procedural gripper's name (``proc_00042``: 42, 0; ``proc9_00042``: 42, 9), else None."""
    m = _PROCEDURAL.match(name)
    return None if m is None else (int(m.group(2)), int(m.group(1) or 0))


@lru_cache(maxsize=64)
def load_dataset_hand(name: str) -> Hand:
    """A catalog hand (``panda-hand``), a held-out hand (``inspire-hand``, :mod:`unigrasp.hands.sources.heldout`)
    or a procedural gripper (``proc_00042``, ``proc7_00042``), cached per process."""
    procedural = procedural_id(name)
    if procedural is not None:
        from unigrasp.hands.model.loader import load_hand
        from unigrasp.hands.sources.procedural import generate_gripper

        seed, stream = procedural
        gname, urdf = generate_gripper(seed, stream)
        hand = load_hand(urdf.encode(), filename=gname + ".urdf")
    else:
        from unigrasp.hands.sources.catalog import catalog, load_catalog_hand
        from unigrasp.hands.sources.heldout import HELD_OUT_HANDS, load_held_out_hand

        if name in HELD_OUT_HANDS:
            hand = load_held_out_hand(name)
        elif name in catalog():
            hand = load_catalog_hand(name)
        else:
            raise ValueError(f"unknown hand {name!r}: neither a catalog hand ({', '.join(catalog())}), a held-out "
                             f"hand ({', '.join(HELD_OUT_HANDS)}) nor proc_NNNNN")
    if not 2 <= hand.n_fingers <= 5:
        raise ValueError(f"{name}: the dataset labels hands with 2 to 5 fingers, this one has {hand.n_fingers}")
    return hand


def tip_distance_ranges(hand: Hand, n: int = 2000, margin: float = 0.01, seed: int = HAND_SEED) -> np.ndarray:
    """ranges : (k, k, 2) [min, max] of |p_i - p_j| over sampled configurations, widened by ``margin`` (metres).

    Samples: ``hand.configurations()`` (central + corners) and ``n`` uniform ones within the limits.
    """
    rng = np.random.default_rng(seed)
    X = np.vstack([hand.configurations(), rng.uniform(hand.lower, hand.upper, size=(n, hand.dof))])
    p, _ = hand.tip_frames(X)  # (B, k, 3)
    D = np.linalg.norm(p[:, :, None] - p[:, None, :], axis=-1)  # (B, k, k)
    return np.stack([np.maximum(D.min(0) - margin, 0.0), D.max(0) + margin], axis=-1)


def tip_distance_filter(ranges: np.ndarray, P: np.ndarray) -> np.ndarray:
    """ok : (M,) bool, the sets P : (M, k, 3) whose pairwise distances fit ``ranges`` (k, k, 2) under
    at least one of the IK's finger-to-contact assignments (contact i at finger ``a[i]``)."""
    k = ranges.shape[0]
    if P.ndim != 3 or P.shape[1:] != (k, 3):
        raise ValueError(f"contact sets must be (M, {k}, 3), got {P.shape}")
    dist = np.linalg.norm(P[:, :, None] - P[:, None, :], axis=-1)  # (M, k, k)
    ok = np.zeros(len(P), dtype=bool)
    for a in assignments(k):  # 2 or 3 assignments
        r = ranges[a][:, a]  # r[i, j] = range of fingers a[i], a[j]
        ok |= ((dist >= r[..., 0]) & (dist <= r[..., 1])).all(axis=(1, 2))
    return ok
