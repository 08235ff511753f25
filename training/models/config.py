"""Model hyperparameters as dataclasses (passed to the constructors, recorded in the manifest).

Defaults are the original code's settings (DESIGN.md section 7) where the paper is silent.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from unigrasp.constants import N_POINTS

#: The hand feature: concat(mean, max, min) of 256-d codes over a hand's configurations.
CODE_DIM = 256
HAND_FEATURE_DIM = 3 * CODE_DIM


@dataclass
class AutoencoderConfig:
    """Gripper autoencoder: PointNet encoder (1x1 convs, max-pool) and an FC decoder to ``n_points`` x 3."""

    encoder: list[int] = field(default_factory=lambda: [64, 64, 128, 128, 256, 256])
    decoder: list[int] = field(default_factory=lambda: [512, 1024])
    n_points: int = N_POINTS

    def __post_init__(self) -> None:
        if not self.encoder or self.encoder[-1] != CODE_DIM:
            raise ValueError(f"the encoder must end at the code width {CODE_DIM}, got {self.encoder}")


@dataclass
class ObjectEncoderConfig:
    """PointNet++ with 5 set-abstraction levels and feature propagation back to L x ``feature_dim``.

    npoints : points kept per level (FPS, computed outside the graph); radii : ball radii in metres;
    nsample : neighbours per ball; sa_mlps / fp_mlps : widths per level (fp from coarse to fine).
    """

    npoints: list[int] = field(default_factory=lambda: [512, 128, 64, 16, 4])
    radii: list[float] = field(default_factory=lambda: [0.01, 0.02, 0.04, 0.08, 0.20])
    nsample: int = 32
    sa_mlps: list[list[int]] = field(default_factory=lambda: [
        [32, 32, 64], [64, 64, 128], [128, 128, 256], [256, 256, 512], [512, 512, 1024]])
    fp_mlps: list[list[int]] = field(default_factory=lambda: [
        [256, 256], [256, 256], [256, 128], [128, 128], [128, 128, 64]])
    hand_mid: int = 256  # projection of the hand feature after the first propagation layer
    hand_fine: int = 64  # projection at full resolution
    feature_dim: int = 64  # F0

    def __post_init__(self) -> None:
        n = len(self.npoints)
        if not (len(self.radii) == len(self.sa_mlps) == len(self.fp_mlps) == n) or n < 2:
            raise ValueError("npoints, radii, sa_mlps and fp_mlps need one entry per level (at least 2)")
        if any(b >= a for a, b in zip(self.npoints[:-1], self.npoints[1:], strict=True)):
            raise ValueError(f"npoints must decrease level by level, got {self.npoints}")


@dataclass
class PSSNConfig:
    """Point set selection network for ``n_fingers`` contacts.

    ks : sets kept after each stage (K1 points, K2 pairs, ...), one per stage; hidden : width of every
    stage's hidden layer; normals_input : whether the cloud's normals are an input; set_geometry : whether
    the later stages see the pairs' geometry and the hand feature; the masks: pair normals
    must oppose (n_i . n_j < pair_cos), triangles need sides > min_side_m, inner angles < max_angle_deg and
    normals within the friction cone (mu) of the contacts' plane.
    """

    n_fingers: int = 2
    ks: list[int] = field(default_factory=lambda: [256])  # one value: the same K at every stage
    #: The cloud's normals are an input: the first level's point features and what the masks test (the
    #: normal head still predicts them). False: the masks use the predicted normals (the paper's form).
    normals_input: bool = False
    #: Each later stage also sees the geometry of every (member, candidate) pair -- distance, and the
    #: normals against each other and the line between them -- and the hand feature, both through their own
    #: slice of the first layer (split weights, as the features). False: features only (the paper's form).
    set_geometry: bool = False
    #: With set_geometry, the stages that extend sets of two or more points also see the set's own shape
    #: (its sides and normals, :func:`training.models.pssn.inner_geometry`), and the hand feature scales
    #: their hidden units as well as offsetting them (training.models.pssn.SetStage). False: the form
    #: shipped until 2026-12-24, whose checkpoints load either way (the new weights start at zero). null: off
    #: (a run begun before the field resumes).
    set_shape: bool | None = None
    #: "paper": the heuristic masks as published; "recall": only tests the oracle's valid sets pass
    #: (training.models.masks.stage_mask).
    masks: str = "paper"
    hidden: int = 64
    #: The hidden width of each later stage (stages 2..N, one value each); null: ``hidden`` for every one.
    #: A stage widened from a trained one keeps its function (training/widen.py).
    stage_hidden: list[int] | None = None
    pair_cos: float = -0.5
    mu: float = 0.42
    min_side_m: float = 0.01
    max_angle_deg: float = 120.0
    encoder: ObjectEncoderConfig = field(default_factory=ObjectEncoderConfig)

    def __post_init__(self) -> None:
        if isinstance(self.encoder, dict):
            self.encoder = ObjectEncoderConfig(**self.encoder)
        if self.masks not in ("paper", "recall"):
            raise ValueError(f"masks must be 'paper' or 'recall', got {self.masks!r}")
        if not 2 <= self.n_fingers <= 5:
            raise ValueError(f"n_fingers must be 2..5, got {self.n_fingers}")
        if len(self.ks) == 1:
            self.ks = self.ks * self.n_fingers
        if len(self.ks) != self.n_fingers or min(self.ks) < 1:
            raise ValueError(f"ks needs one positive K per stage ({self.n_fingers}), got {self.ks}")
        if self.stage_hidden is not None and (len(self.stage_hidden) != self.n_fingers - 1
                                              or min(self.stage_hidden) < 1):
            raise ValueError(f"stage_hidden needs one positive width per later stage ({self.n_fingers - 1}), "
                             f"got {self.stage_hidden}")

    def stage_width(self, stage: int) -> int:
        """The hidden width of stage ``stage`` (2..N)."""
        return self.hidden if self.stage_hidden is None else self.stage_hidden[stage - 2]
