"""The network's half of serving: the gripper encoder as a :class:`HandEmbedder` and object encoder + PSSN
as a :class:`Ranker` (one ONNX graph per finger count), on ONNX Runtime.

The ranker runs the graph of the hand's finger count on the cloud (with the FPS indices the graph
takes as inputs), keeps the sets that passed the network's masks, best first, and adds force closure on
the cloud's normals (``closure_of``), so the IK filter gets them in rank order.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from unigrasp.errors import MethodUnavailableError
from unigrasp.grasp.baseline import Ranking
from unigrasp.grasp.oracle import Cloud
from unigrasp.grasp.reach import in_shape_order
from unigrasp.grasp.verify import closure_of
from unigrasp.hands.model.hand import Hand
from unigrasp.inference.hands import HandEmbedder, PreparedHand
from unigrasp.inference.network_io import ENCODER_INPUT, MASKED_BELOW, NORMALS_INPUT, network_inputs
from unigrasp.inference.sessions import ModelFile, open_sessions

FEATURE_DIM = 768


@dataclass
class OnnxHandEmbedder:
    """The gripper encoder: clouds (C, L, 3) float32 -> (768,) float32 = concat(mean, max, min) of codes."""

    name: str
    version: str
    session: Any

    @classmethod
    def load(cls, model: ModelFile, threads: int | None = None, wide_threads: int | None = None,
             alone: Callable[[], bool] | None = None) -> OnnxHandEmbedder:
        """``threads`` intra-op threads; with ``wide_threads`` and ``alone``, that many for a request alone
        (:func:`unigrasp.inference.sessions.open_sessions`)."""
        return cls(model.name, model.version, open_sessions(model.path, threads, wide_threads, alone))

    def embed(self, clouds: np.ndarray) -> np.ndarray:
        x = np.asarray(clouds, dtype=np.float32)
        if x.ndim != 3 or x.shape[2] != 3 or len(x) < 1:
            raise ValueError(f"clouds must be (C, L, 3), got {x.shape}")
        if len(x) == 1:  # the graph pools over C; one configuration pools to itself
            x = np.concatenate([x, x])
        out = self.session.run(None, {ENCODER_INPUT: x})[0]
        return np.asarray(out, dtype=np.float32).reshape(FEATURE_DIM)


@dataclass
class PSSNNetwork:
    """One exported object encoder + PSSN: its session and the settings its inputs depend on."""

    model: ModelFile
    session: Any
    n_fingers: int
    ks: list[int]
    npoints: list[int]
    takes_normals: bool = False  # the graph has a ``point_normals`` input (trained with normals_input)

    @classmethod
    def load(cls, model: ModelFile, threads: int | None = None, wide_threads: int | None = None,
             alone: Callable[[], bool] | None = None) -> PSSNNetwork:
        """As :meth:`OnnxHandEmbedder.load`."""
        e = model.entry
        return cls(model, open_sessions(model.path, threads, wide_threads, alone), int(e["n_fingers"]),
                   [int(k) for k in e["ks"]], [int(n) for n in e["npoints"]], NORMALS_INPUT in (e.get("inputs") or []))

    def __call__(self, points: np.ndarray, hand: np.ndarray, normals: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """points (L, 3), hand (768,), normals (L, 3) unit (used by a graph that takes them) -> sets (K, n)
        int cloud indices, scores (K,) of the unmasked sets, best first (:meth:`run`'s first two)."""
        sets, scores, _ = self.run(points, hand, normals)
        return sets, scores

    def run(self, points: np.ndarray, hand: np.ndarray, normals: np.ndarray | None = None
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """As :meth:`__call__`, and stage 1's logit of each of the L points (None from a graph exported
        without that output). A cloud with fewer points than K1 is padded by repeating points (a repeated
        point fails every mask, so no set uses one twice)."""
        L = len(points)
        index = np.resize(np.arange(L), max(L, self.ks[0]))
        if self.takes_normals and normals is None:
            raise ValueError(f"{self.model.name} takes the cloud's normals")
        nrm = np.asarray(normals)[index] if self.takes_normals and normals is not None else None
        sets, scores, _, *rest = self.session.run(None, network_inputs(points[index], hand, self.npoints, nrm))
        sets, scores = index[sets[0]], scores[0]
        keep = scores > MASKED_BELOW
        sets, scores = sets[keep], scores[keep]
        distinct = (np.diff(np.sort(sets, axis=1), axis=1) > 0).all(axis=1)
        point_scores = np.asarray(rest[0][0][:L], dtype=np.float64) if rest else None  # index[:L] is 0..L-1
        return sets[distinct].astype(np.int64), scores[distinct].astype(np.float64), point_scores


def network_ranking(hand: Hand, cloud: Cloud, sets: np.ndarray, scores: np.ndarray, *, shape_order: bool,
                    drop_misfits: bool) -> Ranking:
    """A network's sets (K, n) and scores (K,) as the ranking the verifier gets: their force closure on the
    cloud, and with ``shape_order`` the sets the hand's fingertips can take first
    (:func:`unigrasp.grasp.reach.in_shape_order`, those that do not fit left out with ``drop_misfits``)."""
    fc, quality = closure_of(cloud, sets)
    ranking = Ranking(sets, scores, fc, quality, len(sets), "pssn")
    return in_shape_order(hand, cloud, ranking, drop=drop_misfits) if shape_order else ranking


@dataclass
class PSSNRanker:
    """The PSSN ranker: one network per finger count; hands without a feature are embedded on first use."""

    networks: dict[int, PSSNNetwork]
    embedder: HandEmbedder | None = None
    #: Put the sets whose shape the hand's fingertips can take first (:func:`unigrasp.grasp.reach.shape_order`;
    #: 3 fingers; docs/design-notes.md "Shape order").
    shape_order: bool = True
    #: With shape_order, leave out the sets that do not fit, for hands whose shapes the index covers
    #: (:data:`unigrasp.grasp.reach.DROP_COVERAGE`: the verifier would spend its IK on them for nothing).
    drop_misfits: bool = True
    name: str = "unigrasp-pssn"
    version: str = field(default="")

    def __post_init__(self) -> None:
        if not self.version:
            self.version = ",".join(f"{n}f:{net.model.version}" for n, net in sorted(self.networks.items()))

    @property
    def finger_counts(self) -> list[int]:
        return sorted(self.networks)

    def rank(self, prepared: PreparedHand, cloud: Cloud, *, seed: int,
             support_plane: tuple[np.ndarray, float] | None = None, deadline: float | None = None) -> Ranking:
        """``support_plane`` is not a network input: the verifier applies it. ``deadline`` is not used: the
        graph runs whole (about 0.1 s)."""
        n = prepared.hand.n_fingers
        if n not in self.networks:
            raise MethodUnavailableError(
                f"this deployment has no PSSN model for {n}-finger hands (it has "
                f"{', '.join(map(str, self.finger_counts))}); use method 'baseline'")
        if prepared.embedding is None:
            if self.embedder is None:
                raise MethodUnavailableError("this hand has no feature and the deployment no gripper encoder")
            prepared.embedding = np.asarray(self.embedder.embed(prepared.clouds), dtype=np.float32)
        sets, scores, point_scores = self.networks[n].run(cloud.points.astype(np.float32), prepared.embedding,
                                                          cloud.normals.astype(np.float32))
        ranking = network_ranking(prepared.hand, cloud, sets, scores, shape_order=self.shape_order,
                                  drop_misfits=self.drop_misfits)
        return replace(ranking, point_scores=point_scores)
