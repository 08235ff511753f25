"""Request and response bodies of the HTTP API (the contract in docs/API.md, exported as openapi.yaml)."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

Vec3 = tuple[float, float, float]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


# ---------------------------------------------------------------- hands
class ContactFrame(Strict):
    offset: Vec3 = Field(description="contact point on the tip link, in its frame (m)")
    normal: Vec3 = Field(description="outward pad normal in the tip link frame")


class HandOptions(Strict):
    """The ``options`` field of POST /v1/hands (JSON text)."""

    name: str | None = Field(None, max_length=128, description="display name (default: the file's stem)")
    fingers: list[str] | None = Field(None, min_length=2, max_length=5,
                                      description="contact fingertip links, in contact order")
    root_link: str | None = Field(None, max_length=256, description="cut the hand out of an arm at this link")
    contact_frames: dict[str, ContactFrame] = Field(default_factory=dict,
                                                    description="per tip link: contact point and pad normal")


class FingerOut(BaseModel):
    name: str
    tip_link: str
    joints: list[str]


class MimicOut(BaseModel):
    joint: str
    multiplier: float
    offset: float


class JointOut(BaseModel):
    name: str
    type: str
    lower: float
    upper: float
    mimic: MimicOut | None


class EmbeddingOut(BaseModel):
    dim: int
    configurations: int
    ms: float


class Hand(BaseModel):
    id: str = Field(description="derived from the uploaded bytes and the options")
    name: str
    format: Literal["urdf", "mjcf"]
    dof: int = Field(description="independent joints")
    n_fingers: int
    fingers: list[FingerOut]
    joints: list[JointOut] = Field(description="every movable joint, mimic followers included")
    embedding: EmbeddingOut | None = Field(description="null while the deployment has no gripper encoder")
    warnings: list[str] = Field(default_factory=list,
                                description="what the loader fixed or ignored in the description")
    created_at: str = Field(description="ISO 8601, UTC")


class HandList(BaseModel):
    hands: list[Hand]


# ---------------------------------------------------------------- grasps
class SupportPlane(Strict):
    normal: Vec3 = Field(description="plane normal, pointing to the side the hand stays on")
    offset: float = Field(0.0, description="plane: normal . x = offset")

    @field_validator("normal")
    @classmethod
    def _nonzero(cls, v: Vec3) -> Vec3:
        n = math.sqrt(sum(c * c for c in v))
        if not math.isfinite(n) or n < 1e-9:
            raise ValueError("the support plane's normal must be a finite, non-zero vector")
        return v

    @field_validator("offset")
    @classmethod
    def _finite(cls, v: float) -> float:
        if not math.isfinite(v):
            raise ValueError("the support plane's offset must be finite")
        return v


class GraspParams(Strict):
    """Everything of a grasp request but the cloud (the ``params`` field when the cloud is a file)."""

    top_k: int = Field(10, ge=1, le=100)
    method: Literal["pssn", "baseline"] | None = Field(
        None, description="pssn (the network) or baseline (the analytic planner); default: pssn when the "
                          "deployment has the network, else baseline")
    ik: bool = Field(True, description="false: the ranked contact sets without IK (no pose, no joints)")
    timeout_ms: int | None = Field(None, ge=1, le=60_000, description="time budget, counted from arrival")
    support_plane: SupportPlane | None = None
    seed: int = Field(0, ge=0, le=2**31 - 1)


class GraspRequest(GraspParams):
    points: list[list[float]] = Field(description="(N, 3), 64 <= N <= UNIGRASP_MAX_POINTS, metres")
    normals: list[list[float]] | None = Field(None, description="(N, 3) outward; estimated when absent")


class Contact(BaseModel):
    finger: str
    index: int = Field(description="index into the points as sent")
    point: Vec3
    normal: Vec3
    pad_offset: Vec3 | None = Field(
        None, description="the point of the finger's tip link, in that link's frame, that touches the contact: "
                          "its contact frame offset, the distal end of the same pad (a low object near a "
                          "table is taken with the pads' ends), or on a round tip or a pad's end edge the point "
                          "that touches with the pad rolled towards the fingertip's end; null when ik is false")


class Pose(BaseModel):
    position: Vec3
    orientation: tuple[float, float, float, float] = Field(description="quaternion [x, y, z, w]")


class GraspOut(BaseModel):
    rank: int
    score: float
    quality: float = Field(description="force-closure quality Q")
    contacts: list[Contact]
    hand_pose: Pose | None = Field(description="hand root pose in the cloud's frame; null when ik is false")
    joint_positions: dict[str, float] | None = Field(description="every non-fixed joint, mimic included")
    approach: Vec3 | None = Field(description="unit direction the hand moves in to close")
    ik_error_mm: float | None
    source: Literal["pssn", "baseline"] | None = Field(
        None, description="which ranker proposed this set: with method pssn, the network's sets come first and, "
                          "when they run out before top_k grasps are found and time is left, the baseline's "
                          "(scores stay non-increasing down the list)")


class ModelRef(BaseModel):
    name: str
    version: str


class Stats(BaseModel):
    candidates: int = Field(description="ranked contact sets")
    force_closure: int = Field(description="of them, in force closure")
    ik_solved: int = Field(description="of those verified, IK solved")
    collision_free: int = Field(description="of those, collision free (valid)")
    timed_out: bool = Field(description="the time budget ran out before top_k were found")


class Timing(BaseModel):
    preprocess: float
    network: float = Field(description="ranking: the network, or the analytic ranker for method=baseline")
    ik: float = Field(description="verification: IK, collision and force closure in rank order")
    total: float


class GraspResponse(BaseModel):
    hand_id: str
    model: ModelRef
    grasps: list[GraspOut]
    candidates_evaluated: int = Field(description="sets the verifier checked")
    stats: Stats
    timing_ms: Timing


# ---------------------------------------------------------------- service
class Health(BaseModel):
    status: Literal["ok"]


class Ready(BaseModel):
    status: Literal["ready", "not ready"]
    store: str
    models: list[str]
    methods: list[str]
    reasons: list[str] = Field(default_factory=list)


class Problem(BaseModel):
    type: str
    title: str
    status: int
    detail: str
