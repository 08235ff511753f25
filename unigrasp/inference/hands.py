"""Everything heavy about a hand, done once at registration: configurations, surface clouds, the
collision pieces and kinematic tables IK uses, and (once a gripper encoder is shipped) the hand feature.

A :class:`PreparedHand` is what the service keeps per registered hand in its bounded cache.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from unigrasp.grasp.baseline import MORE_CONFIGS
from unigrasp.grasp.clearance import clearance_table
from unigrasp.grasp.collision import collision_model
from unigrasp.grasp.ik import distal_hand, rolled_hand
from unigrasp.grasp.proposals import CONFIGS, MAX_FINGERS, MIN_FINGERS, SERVICE_SHAPE_SEED, hand_shapes
from unigrasp.grasp.reach import shape_index
from unigrasp.hands.model.hand import Hand


class HandEmbedder(Protocol):
    """The gripper encoder: surface clouds of a hand's configurations -> its feature."""

    name: str
    version: str

    def embed(self, clouds: np.ndarray) -> np.ndarray:
        """clouds : (C, L, 3) float32 in the hand root frame -> (768,) float32."""
        ...


@dataclass
class PreparedHand:
    """A loaded hand and what is derived from it once.

    configurations : (C, d) central first, then boundary corners; clouds : (C, L, 3) float32 surface
    clouds at them; embedding : (768,) float32 or None without a gripper encoder; timing_ms : where the
    preparation time went.
    """

    hand: Hand
    configurations: np.ndarray
    clouds: np.ndarray
    embedding: np.ndarray | None = None
    timing_ms: dict[str, float] = field(default_factory=dict)

    @property
    def embedding_ms(self) -> float | None:
        return self.timing_ms.get("embedding")


def prepare_hand(hand: Hand, embedder: HandEmbedder | None = None) -> PreparedHand:
    """Sample configurations and surface clouds, compile the IK and collision tables, embed if possible."""
    t0 = time.perf_counter()
    C = hand.configurations()
    clouds = hand.surface_clouds(C).astype(np.float32)
    t1 = time.perf_counter()
    # Tables that IK and collision build on first use: the collision pieces, the tree's cached arrays
    # (touched by one Jacobian evaluation), the approach direction, the hand touching with its distal pad
    # points and with its round tips rolled, and the support-plane clearance table (used whenever a request
    # gives a table).
    collision_model(hand)
    hand.tip_jacobians(hand.central[None])
    _ = hand.approach
    distal_hand(hand)
    rolled_hand(hand)
    clearance_table(hand)
    shape_index(hand)  # 3 fingers: the fingertip shapes both rankers' sets are ordered by (unigrasp.grasp.reach)
    if MIN_FINGERS <= hand.n_fingers <= MAX_FINGERS:  # the configurations the baseline's proposals match
        for n in (CONFIGS, MORE_CONFIGS) if hand.n_fingers <= 3 else (CONFIGS,):
            hand_shapes(hand, n, seed=SERVICE_SHAPE_SEED)
    t2 = time.perf_counter()
    timing = {"clouds": (t1 - t0) * 1e3, "tables": (t2 - t1) * 1e3}
    emb = None
    if embedder is not None:
        emb = np.asarray(embedder.embed(clouds), dtype=np.float32).reshape(-1)
        timing["embedding"] = (time.perf_counter() - t2) * 1e3
    timing["total"] = (time.perf_counter() - t0) * 1e3
    return PreparedHand(hand, C, clouds, emb, timing)
