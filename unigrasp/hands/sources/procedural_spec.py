"""A procedural gripper's specification and the geometry it implies: links, joints, pads, spans.

Conventions (the rest of the hands layer relies on them) are in :mod:`unigrasp.hands.sources.procedural`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from unigrasp.geometry import axis_angle_matrix

#: The open span between the pads is drawn in this range (the paper's 10 to 30 cm).
DIAMETER_RANGE = (0.10, 0.30)
#: At most this many movable joints per gripper (the paper's 1 to 12).
MAX_JOINTS = 12
#: Closed pads stop at most this far from the grasp axis, so 2 to 5 cm objects can be grasped.
CLOSED_GAP_MAX = 0.012
#: Decimals written to the URDF (0.1 um, 0.1 urad).
DECIMALS = 7
#: Steps of the closing path searched for the curl joint limits.
PATH_STEPS = 201


@dataclass(frozen=True)
class FingerSpec:
    """One finger: where its base sits on the palm and its chain, base to tip.

    ``lengths`` are the segment lengths: with a prismatic joint, ``lengths[0]`` is the jaw it moves and
    every further segment is a phalanx behind a curl joint; without one, every segment is a phalanx.
    """

    angle: float  # position of the base around z (rad); the finger frame is yawed by angle + pi
    radius: float  # distance of the base from the z axis (prismatic: of the open jaw's centre line)
    spread: float  # half range of the spread joint about z (rad); 0.0: no spread joint
    stroke: float  # travel of the prismatic joint (m); 0.0: no prismatic joint
    lengths: tuple[float, ...]
    curl_open: tuple[float, ...]  # lower limits of the curl joints (rad)
    curl_close: tuple[float, ...]  # upper limits of the curl joints (rad)
    #: offset of the base across the radial direction, along (-sin angle, cos angle) (m): the "row" layout's
    #: fingers side by side, curling in parallel planes; 0.0 for every other layout
    lateral: float = 0.0

    @property
    def n_joints(self) -> int:
        """Number of movable joints of this finger."""
        return len(self.curl_open) + int(self.stroke > 0.0) + int(self.spread > 0.0)


@dataclass(frozen=True)
class GripperSpec:
    """The sampled parameters of one procedural gripper; :func:`to_urdf` writes it as URDF."""

    seed: int
    stream: int
    family: str  # "parallel" or "revolute"
    layout: str  # "opposed" (2 fingers), "circle" or "barrett" (3 fingers), "row" (4 or 5: a thumb and a row)
    diameter: float  # max distance between the pads' contact points at the open configuration (m)
    palm_shape: str  # "box" or "cylinder"
    palm_size: tuple[float, float, float]  # box sizes (x, y, z), or cylinder (radius, radius, height)
    link_shape: str  # "box", "cylinder" or "capsule" (a cylinder with sphere caps)
    link_thickness: float  # along the finger's x; the diameter of cylinders and capsules
    link_width: float  # along the finger's y; equals the thickness for cylinders and capsules
    knuckle_height: float  # height of the spread knuckle (fingers with a spread joint)
    pad_shape: str  # "box" or "sphere"
    pad_size: tuple[float, float, float]  # box (thickness, width, length), or sphere (r, r, r)
    couple_fingers: bool  # slide and curl joints of fingers 1.. mimic those of finger 0
    couple_spread: bool  # finger 2's spread joint mimics finger 1's with multiplier -1
    curl_ratio: tuple[float, ...]  # curl c > 0 mimics the finger's curl 0 with multiplier curl_ratio[c-1]
    effort: tuple[float, float]  # joint effort limits (revolute N m, prismatic N)
    velocity: tuple[float, float]  # joint velocity limits (revolute rad/s, prismatic m/s)
    fingers: tuple[FingerSpec, ...]

    @property
    def n_fingers(self) -> int:
        """Number of fingers (2 or 3; 4 or 5 in the "row" layout)."""
        return len(self.fingers)

    @property
    def n_joints(self) -> int:
        """Movable joints, mimic joints included (pinocchio's ``nq`` without mimic)."""
        return sum(f.n_joints for f in self.fingers)

    @property
    def n_independent(self) -> int:
        """Movable joints that are not mimic joints (pinocchio's ``nq`` with ``mimic=True``)."""
        return sum(j.mimic is None for j in build(self)[0])

    def key(self) -> tuple[float, ...]:
        """Every numeric parameter, rounded to the URDF's precision, as one flat tuple (for hashing)."""
        v: list[float] = [self.n_fingers, self.diameter, *self.palm_size, self.link_thickness,
                          self.link_width, self.knuckle_height, *self.pad_size, *self.curl_ratio,
                          *self.effort, *self.velocity]
        for f in self.fingers:
            v += [f.angle, f.radius, f.spread, f.stroke, *f.lengths, *f.curl_open, *f.curl_close]
            v += [f.lateral] if f.lateral else []
        return tuple(np.round(np.asarray(v, dtype=float), DECIMALS).tolist())


@dataclass(frozen=True)
class JointSpec:
    name: str
    kind: str  # "revolute" or "prismatic"
    parent: str
    child: str
    xyz: tuple[float, float, float]
    yaw: float
    axis: tuple[int, int, int]
    lower: float
    upper: float
    open: float
    mimic: tuple[str, float, float] | None  # (independent joint, multiplier, offset)


#: A primitive in its link frame: (shape, size, centre). Sizes: box (x, y, z); cylinder (radius,
#: length, 0) along z; sphere (radius, 0, 0).
Geom = tuple[str, tuple[float, float, float], tuple[float, float, float]]


# ------------------------------------------------------------------------------------ structure
def _segment(spec: GripperSpec, length: float) -> list[Geom]:
    """A jaw or phalanx from z = 0 to z = length in its link frame."""
    t, w, half = spec.link_thickness, spec.link_width, 0.5 * length
    if spec.link_shape == "box":
        return [("box", (t, w, length), (0.0, 0.0, half))]
    r = 0.5 * t
    if spec.link_shape == "capsule" and length > 3.0 * r:
        return [("cylinder", (r, length - 2.0 * r, 0.0), (0.0, 0.0, half)),
                ("sphere", (r, 0.0, 0.0), (0.0, 0.0, r)), ("sphere", (r, 0.0, 0.0), (0.0, 0.0, length - r))]
    return [("cylinder", (r, length, 0.0), (0.0, 0.0, half))]


def _pad(spec: GripperSpec, length: float) -> tuple[Geom, np.ndarray]:
    """The pad on the inner (+x) face of a tip segment of ``length``, and its contact point (3,)."""
    t2, (a, b, c) = 0.5 * spec.link_thickness, spec.pad_size
    if spec.pad_shape == "box":
        z = length - 0.5 * c
        return ("box", (a, b, c), (t2 + 0.5 * a, 0.0, z)), np.array([t2 + a, 0.0, z])
    return ("sphere", (a, 0.0, 0.0), (t2, 0.0, length - a)), np.array([t2 + a, 0.0, length - a])


def build(spec: GripperSpec) -> tuple[list[JointSpec], dict[str, list[Geom]]]:
    """The movable joints (parents first) and every link's primitives."""
    h = spec.palm_size[2]
    if spec.palm_shape == "box":
        geoms: dict[str, list[Geom]] = {"palm": [("box", spec.palm_size, (0.0, 0.0, 0.5 * h))]}
    else:
        geoms = {"palm": [("cylinder", (spec.palm_size[0], h, 0.0), (0.0, 0.0, 0.5 * h))]}
    joints: list[JointSpec] = []
    mimic: dict[str, tuple[str, float, float]] = {}
    for i, f in enumerate(spec.fingers):
        # (kind, axis, lower, upper, open, child segment length or None for the knuckle, own mimic)
        chain: list[tuple[str, str, tuple[int, int, int], float, float, float, float | None,
                          tuple[str, float, float] | None]] = []
        if f.spread > 0.0:
            m = ("finger1_spread", -1.0, 0.0) if spec.couple_spread and i == 2 else None
            chain.append(("spread", "revolute", (0, 0, 1), -f.spread, f.spread, 0.0, None, m))
        segs = list(f.lengths)
        if f.stroke > 0.0:
            lead = ("finger0_slide", 1.0, 0.0) if spec.couple_fingers and i > 0 else None
            chain.append(("slide", "prismatic", (1, 0, 0), 0.0, f.stroke, 0.0, segs.pop(0), lead))
        for c, (lo, hi) in enumerate(zip(f.curl_open, f.curl_close, strict=True)):
            m = None
            if spec.couple_fingers and i > 0:
                m = (f"finger0_curl{c}", 1.0, 0.0)
            elif c > 0 and spec.curl_ratio:
                r = spec.curl_ratio[c - 1]
                m = (f"finger{i}_curl0", r, lo - r * f.curl_open[0])
            chain.append((f"curl{c}", "revolute", (0, 1, 0), lo, hi, lo, segs[c], m))
        parent, yaw = "palm", f.angle + np.pi
        xyz = (f.radius * np.cos(f.angle) - f.lateral * np.sin(f.angle),
               f.radius * np.sin(f.angle) + f.lateral * np.cos(f.angle), h)
        for k, (tag, kind, axis, lo, hi, q0, length, m) in enumerate(chain):
            name = f"finger{i}_{tag}"
            child = f"finger{i}_tip" if k == len(chain) - 1 else f"finger{i}_link{k}"
            if m is not None and m[0] in mimic:  # resolve a chain: q = m1 (m0 q_lead + o0) + o1
                leader, m0, o0 = mimic[m[0]]
                m = (leader, m[1] * m0, m[1] * o0 + m[2])
            if m is not None:
                mimic[name] = m
            joints.append(JointSpec(name, kind, parent, child, xyz, yaw, axis, lo, hi, q0, m))
            if length is None:
                geoms[child] = [("cylinder", (knuckle_radius(spec), spec.knuckle_height, 0.0),
                                 (0.0, 0.0, 0.5 * spec.knuckle_height))]
                xyz = (0.0, 0.0, spec.knuckle_height)
            else:
                geoms[child] = _segment(spec, length)
                xyz = (0.0, 0.0, length)
            parent, yaw = child, 0.0
        geoms[f"finger{i}_tip"].append(_pad(spec, f.lengths[-1])[0])
    return joints, geoms


def knuckle_radius(spec: GripperSpec) -> float:
    return 0.5 * float(np.hypot(spec.link_thickness, spec.link_width))


def pad_contacts(spec: GripperSpec) -> tuple[np.ndarray, np.ndarray]:
    """Contact point on each finger's pad and the pad's outward unit normal, in its tip link frame.

    Returns points, normals : (n_fingers, 3) float.
    """
    pts = np.stack([_pad(spec, f.lengths[-1])[1] for f in spec.fingers])
    return pts, np.tile([1.0, 0.0, 0.0], (spec.n_fingers, 1))


def open_configuration(spec: GripperSpec) -> dict[str, float]:
    """Joint name -> value at the open configuration (every movable joint, mimic joints included)."""
    return {j.name: j.open for j in build(spec)[0]}


def closed_configuration(spec: GripperSpec) -> dict[str, float]:
    """Joint name -> value with every pad within ``CLOSED_GAP_MAX`` of the grasp axis.

    Prismatic and revolute-finger curl joints at their upper limit; curl joints on top of a jaw stay
    open (curling them too would cross the axis); spread joints at 0.
    """
    joints = build(spec)[0]
    jawed = {j.name.split("_")[0] for j in joints if j.kind == "prismatic"}  # fingers with a slide
    stay = {j.name for j in joints if j.name.endswith("spread")
            or (j.kind == "revolute" and j.name.split("_")[0] in jawed)}
    return {j.name: j.open if j.name in stay else j.upper for j in joints}


# ----------------------------------------------------------------------------------- kinematics
def tip_poses(joints: list[JointSpec], q: np.ndarray, n_fingers: int) -> np.ndarray:
    """(B, n_joints) joint values in ``joints`` order -> (B, n_fingers, 4, 4) tip link poses in the palm."""
    B = q.shape[0]
    T: dict[str, np.ndarray] = {"palm": np.broadcast_to(np.eye(4), (B, 4, 4))}
    for k, j in enumerate(joints):
        c, s = np.cos(j.yaw), np.sin(j.yaw)
        origin = np.array([[c, -s, 0, j.xyz[0]], [s, c, 0, j.xyz[1]], [0, 0, 1, j.xyz[2]], [0, 0, 0, 1]])
        motion = np.tile(np.eye(4), (B, 1, 1))
        a = np.asarray(j.axis, dtype=float)
        if j.kind == "prismatic":
            motion[:, :3, 3] = q[:, k, None] * a
        else:
            motion[:, :3, :3] = axis_angle_matrix(a, q[:, k])
        T[j.child] = T[j.parent] @ origin @ motion
    return np.stack([T[f"finger{i}_tip"] for i in range(n_fingers)], axis=1)


def contacts_world(spec: GripperSpec, joints: list[JointSpec], q: np.ndarray) -> np.ndarray:
    """(B, n_joints) -> (B, n_fingers, 3) pad contact points in the palm frame."""
    T = tip_poses(joints, q, spec.n_fingers)
    pts = pad_contacts(spec)[0]
    return np.einsum("bfij,fj->bfi", T[..., :3, :3], pts) + T[..., :3, 3]


def max_pair(p: np.ndarray) -> float:
    """(n, d) points -> largest pairwise distance."""
    return float(np.max(np.linalg.norm(p[:, None] - p[None], axis=-1)))


def spans(xy: np.ndarray, z: np.ndarray) -> np.ndarray:
    """(P, n, 2) points' xy for P radii and (n,) heights -> (P,) largest pairwise distance."""
    pts = np.concatenate([xy, np.broadcast_to(z[:, None], (*xy.shape[:2], 1))], axis=-1)
    return np.linalg.norm(pts[:, :, None] - pts[:, None], axis=-1).max(axis=(1, 2))


def open_span(spec: GripperSpec) -> float:
    """Largest distance between two pad contact points at the open configuration (m), by FK."""
    joints = build(spec)[0]
    q = np.array([[j.open for j in joints]])
    return max_pair(contacts_world(spec, joints, q)[0])
