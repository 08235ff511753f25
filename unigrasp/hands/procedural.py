"""Seeded procedural grippers, written as URDF text with primitive geometry (DESIGN.md section 3).

The paper trains its gripper autoencoder on 2000 procedurally generated grippers: two and three fingers,
prismatic and revolute joints, one to twelve joints, a diameter of 10 to 30 cm. This module samples such
grippers from a seed, in two families that cover the real hands of the catalog:

- ``parallel``: every finger slides radially on a prismatic joint (parallel jaws, a three-jaw chuck),
  maybe with one or two revolute joints on top of the jaw; the jaws may mimic the first one, so a
  parallel-jaw gripper can have a single independent joint.
- ``revolute``: multi-phalanx fingers with 1 to 4 curl joints each, the distal ones maybe mimicking the
  proximal one (underactuated fingers); three fingers either on a circle or in a Barrett / Robotiq-3F
  layout (a thumb opposing two fingers, which may have a spread joint about z, maybe coupled).

Conventions the rest of the hands layer relies on:

- the root link is ``palm``, its frame at the origin; the palm fills ``0 <= z <= palm height``;
- fingers point along +z (the approach direction); the grasp centre is on the +z axis;
- finger ``i`` is a chain of movable joints from the palm to its leaf link ``finger{i}_tip``, which carries
  the pad; :func:`pad_contacts` gives the pad's contact point and normal in that link frame;
- in every finger frame x points inward (towards the grasp axis) and y is the curl axis: curl joints
  (about +y) and prismatic joints (along +x) close for increasing values, from the lower limit (open)
  to the upper limit (closed); spread joints are open at 0. :func:`open_configuration` lists the values;
- a mimic joint always names an independent joint (chains are resolved here).

Sampling rejects the rare draw that breaks a constraint (a finger that cannot reach the grasp axis, a
span outside 10 to 30 cm, fingers too close at the base), so a seed always gives the same gripper.
Units are metres and radians.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass, replace
from itertools import combinations

import numpy as np

from unigrasp.geometry import axis_angle_matrix

#: The open span between the pads is drawn in this range (the paper's 10 to 30 cm).
DIAMETER_RANGE = (0.10, 0.30)
#: At most this many movable joints per gripper (the paper's 1 to 12).
MAX_JOINTS = 12
#: Closed pads stop at most this far from the grasp axis, so 2 to 5 cm objects can be grasped.
CLOSED_GAP_MAX = 0.012
#: One density for every primitive (kg/m^3): aluminium and plastic, roughly.
DENSITY = 1500.0
#: Decimals written to the URDF (0.1 um, 0.1 urad).
DECIMALS = 7
#: Steps of the closing path searched for the curl joint limits.
PATH_STEPS = 201
_MAX_TRIES = 500
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.-]*$")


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
    layout: str  # "opposed" (2 fingers), "circle" or "barrett" (3 fingers)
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
        """Number of fingers (2 or 3)."""
        return len(self.fingers)

    @property
    def n_joints(self) -> int:
        """Movable joints, mimic joints included (pinocchio's ``nq`` without mimic)."""
        return sum(f.n_joints for f in self.fingers)

    @property
    def n_independent(self) -> int:
        """Movable joints that are not mimic joints (pinocchio's ``nq`` with ``mimic=True``)."""
        return sum(j.mimic is None for j in _build(self)[0])

    def key(self) -> tuple[float, ...]:
        """Every numeric parameter, rounded to the URDF's precision, as one flat tuple (for hashing)."""
        v: list[float] = [self.n_fingers, self.diameter, *self.palm_size, self.link_thickness,
                          self.link_width, self.knuckle_height, *self.pad_size, *self.curl_ratio,
                          *self.effort, *self.velocity]
        for f in self.fingers:
            v += [f.angle, f.radius, f.spread, f.stroke, *f.lengths, *f.curl_open, *f.curl_close]
        return tuple(np.round(np.asarray(v, dtype=float), DECIMALS).tolist())


@dataclass(frozen=True)
class _Joint:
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
_Geom = tuple[str, tuple[float, float, float], tuple[float, float, float]]


# ------------------------------------------------------------------------------------ structure
def _segment(spec: GripperSpec, length: float) -> list[_Geom]:
    """A jaw or phalanx from z = 0 to z = length in its link frame."""
    t, w, half = spec.link_thickness, spec.link_width, 0.5 * length
    if spec.link_shape == "box":
        return [("box", (t, w, length), (0.0, 0.0, half))]
    r = 0.5 * t
    if spec.link_shape == "capsule" and length > 3.0 * r:
        return [("cylinder", (r, length - 2.0 * r, 0.0), (0.0, 0.0, half)),
                ("sphere", (r, 0.0, 0.0), (0.0, 0.0, r)), ("sphere", (r, 0.0, 0.0), (0.0, 0.0, length - r))]
    return [("cylinder", (r, length, 0.0), (0.0, 0.0, half))]


def _pad(spec: GripperSpec, length: float) -> tuple[_Geom, np.ndarray]:
    """The pad on the inner (+x) face of a tip segment of ``length``, and its contact point (3,)."""
    t2, (a, b, c) = 0.5 * spec.link_thickness, spec.pad_size
    if spec.pad_shape == "box":
        z = length - 0.5 * c
        return ("box", (a, b, c), (t2 + 0.5 * a, 0.0, z)), np.array([t2 + a, 0.0, z])
    return ("sphere", (a, 0.0, 0.0), (t2, 0.0, length - a)), np.array([t2 + a, 0.0, length - a])


def _build(spec: GripperSpec) -> tuple[list[_Joint], dict[str, list[_Geom]]]:
    """The movable joints (parents first) and every link's primitives."""
    h = spec.palm_size[2]
    if spec.palm_shape == "box":
        geoms: dict[str, list[_Geom]] = {"palm": [("box", spec.palm_size, (0.0, 0.0, 0.5 * h))]}
    else:
        geoms = {"palm": [("cylinder", (spec.palm_size[0], h, 0.0), (0.0, 0.0, 0.5 * h))]}
    joints: list[_Joint] = []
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
        xyz = (f.radius * np.cos(f.angle), f.radius * np.sin(f.angle), h)
        for k, (tag, kind, axis, lo, hi, q0, length, m) in enumerate(chain):
            name = f"finger{i}_{tag}"
            child = f"finger{i}_tip" if k == len(chain) - 1 else f"finger{i}_link{k}"
            if m is not None and m[0] in mimic:  # resolve a chain: q = m1 (m0 q_lead + o0) + o1
                leader, m0, o0 = mimic[m[0]]
                m = (leader, m[1] * m0, m[1] * o0 + m[2])
            if m is not None:
                mimic[name] = m
            joints.append(_Joint(name, kind, parent, child, xyz, yaw, axis, lo, hi, q0, m))
            if length is None:
                geoms[child] = [("cylinder", (_knuckle_radius(spec), spec.knuckle_height, 0.0),
                                 (0.0, 0.0, 0.5 * spec.knuckle_height))]
                xyz = (0.0, 0.0, spec.knuckle_height)
            else:
                geoms[child] = _segment(spec, length)
                xyz = (0.0, 0.0, length)
            parent, yaw = child, 0.0
        geoms[f"finger{i}_tip"].append(_pad(spec, f.lengths[-1])[0])
    return joints, geoms


def _knuckle_radius(spec: GripperSpec) -> float:
    return 0.5 * float(np.hypot(spec.link_thickness, spec.link_width))


def pad_contacts(spec: GripperSpec) -> tuple[np.ndarray, np.ndarray]:
    """Contact point on each finger's pad and the pad's outward unit normal, in its tip link frame.

    Returns points, normals : (n_fingers, 3) float.
    """
    pts = np.stack([_pad(spec, f.lengths[-1])[1] for f in spec.fingers])
    return pts, np.tile([1.0, 0.0, 0.0], (spec.n_fingers, 1))


def open_configuration(spec: GripperSpec) -> dict[str, float]:
    """Joint name -> value at the open configuration (every movable joint, mimic joints included)."""
    return {j.name: j.open for j in _build(spec)[0]}


def closed_configuration(spec: GripperSpec) -> dict[str, float]:
    """Joint name -> value with every pad within ``CLOSED_GAP_MAX`` of the grasp axis.

    Prismatic and revolute-finger curl joints at their upper limit; curl joints on top of a jaw stay
    open (curling them too would cross the axis); spread joints at 0.
    """
    joints = _build(spec)[0]
    jawed = {j.name.split("_")[0] for j in joints if j.kind == "prismatic"}  # fingers with a slide
    stay = {j.name for j in joints if j.name.endswith("spread")
            or (j.kind == "revolute" and j.name.split("_")[0] in jawed)}
    return {j.name: j.open if j.name in stay else j.upper for j in joints}


# ----------------------------------------------------------------------------------- kinematics
def _tip_poses(joints: list[_Joint], q: np.ndarray, n_fingers: int) -> np.ndarray:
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


def _contacts_world(spec: GripperSpec, joints: list[_Joint], q: np.ndarray) -> np.ndarray:
    """(B, n_joints) -> (B, n_fingers, 3) pad contact points in the palm frame."""
    T = _tip_poses(joints, q, spec.n_fingers)
    pts = pad_contacts(spec)[0]
    return np.einsum("bfij,fj->bfi", T[..., :3, :3], pts) + T[..., :3, 3]


def _max_pair(p: np.ndarray) -> float:
    """(n, d) points -> largest pairwise distance."""
    return float(np.max(np.linalg.norm(p[:, None] - p[None], axis=-1)))


def _spans(xy: np.ndarray, z: np.ndarray) -> np.ndarray:
    """(P, n, 2) points' xy for P radii and (n,) heights -> (P,) largest pairwise distance."""
    pts = np.concatenate([xy, np.broadcast_to(z[:, None], (*xy.shape[:2], 1))], axis=-1)
    return np.linalg.norm(pts[:, :, None] - pts[:, None], axis=-1).max(axis=(1, 2))


def open_span(spec: GripperSpec) -> float:
    """Largest distance between two pad contact points at the open configuration (m), by FK."""
    joints = _build(spec)[0]
    q = np.array([[j.open for j in joints]])
    return _max_pair(_contacts_world(spec, joints, q)[0])


# ------------------------------------------------------------------------------------- sampling
def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _phalanges(rng: np.random.Generator, n: int, reach: float,
               ratio: tuple[float, ...]) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """Lengths, open angles and maximal curl angles of a finger of ``n`` phalanges."""
    prop = rng.dirichlet(np.full(n, 4.0))
    if rng.random() < 0.7:  # proximal phalanges longest, as in most hands
        prop = np.sort(prop)[::-1]
    lengths = np.maximum(np.clip(reach * _u(rng, 1.15, 1.7), 0.05, 0.28) * prop, 0.015)
    open0 = np.radians(_u(rng, -10.0, 0.0))  # the proximal joint may splay the open finger outward
    max0 = np.radians(_u(rng, 60.0, 100.0))
    distal = [r * (max0 - open0) for r in ratio] if ratio else list(np.radians(rng.uniform(15.0, 60.0, n - 1)))
    return (tuple(lengths.tolist()), (float(open0), *([0.0] * (n - 1))),
            (float(max0), *(float(d) for d in distal)))


def _draw(rng: np.random.Generator, seed: int, stream: int) -> GripperSpec | None:
    """One try: a spec, or None when the draw breaks a constraint."""
    family = "parallel" if rng.random() < 0.35 else "revolute"
    n = 2 if rng.random() < (0.7 if family == "parallel" else 0.5) else 3
    if n == 2:
        layout, angles = "opposed", [0.0, np.pi]
    elif family == "parallel" or rng.random() < 0.5:
        layout, angles = "circle", [0.0, 2.0 * np.pi / 3.0, 4.0 * np.pi / 3.0]
    else:
        a = np.radians(_u(rng, 25.0, 60.0))
        layout, angles = "barrett", [0.0, np.pi - a, np.pi + a]
    u = np.stack([np.cos(angles), np.sin(angles)], axis=1)  # (n, 2) outward directions of the bases
    link_shape = str(rng.choice(["box", "cylinder", "capsule"]))
    t = _u(rng, 0.012, 0.028)
    w = _u(rng, 0.012, 0.03) if link_shape == "box" else t
    if rng.random() < 0.6:
        pad_shape, pad = "box", (_u(rng, 0.002, 0.006), w * _u(rng, 0.6, 1.0), _u(rng, 0.01, 0.03))
    else:
        r = min(t, w) * _u(rng, 0.3, 0.6)
        pad_shape, pad = "sphere", (r, r, r)
    nominal = _u(rng, *DIAMETER_RANGE)
    p_open = nominal / _max_pair(u)  # radius of the open pads' circle, as if the pads were level
    jam = 0.5 * w / np.sqrt(3.0) + 0.001 if n == 3 else 0.0  # three jaws meet at this radius
    p_closed = max(_u(rng, 0.001, 0.008), jam)

    spread, couple_spread = 0.0, False
    ratio: tuple[float, ...] = ()
    if family == "parallel":
        n_extra = int(rng.choice([0, 1, 2], p=[0.6, 0.25, 0.15]))
        couple = bool(rng.random() < 0.5)
        if n_extra == 2 and rng.random() < 0.3:
            ratio = (_u(rng, 0.4, 1.0),)
        lengths = (_u(rng, 0.04, 0.10), *rng.uniform(0.02, 0.05, n_extra).tolist())
        cmax = np.radians(rng.uniform(20.0, 60.0, n_extra))
        if ratio:
            cmax[1] = ratio[0] * cmax[0]
        shapes = [(lengths, (0.0,) * n_extra, tuple(cmax.tolist()))] * n
        stroke = p_open - p_closed
    else:
        if layout == "barrett" and rng.random() < 0.6:
            spread, couple_spread = np.radians(_u(rng, 10.0, 45.0)), bool(rng.random() < 0.6)
        p4 = [0.2, 0.3, 0.3, 0.2]
        counts = ([int(rng.choice(4, p=p4)) + 1] * n if rng.random() < 0.7
                  else (rng.choice(4, size=n, p=p4) + 1).tolist())
        while sum(counts) + (2 if spread else 0) > MAX_JOINTS:
            counts[int(np.argmax(counts))] -= 1
        uniform = len(set(counts)) == 1
        couple = uniform and bool(rng.random() < 0.3)
        if uniform and counts[0] > 1 and rng.random() < 0.35:
            ratio = tuple(rng.uniform(0.25, 0.8, counts[0] - 1).tolist())
        if uniform and (couple or rng.random() < 0.6):
            shapes = [_phalanges(rng, counts[0], p_open, ratio)] * n
        else:
            shapes = [_phalanges(rng, c, p_open, ratio) for c in counts]
        stroke = 0.0
    tip_min = min(sh[0][-1] for sh in shapes)  # the pad must fit on the shortest tip segment
    pad = (pad[0], pad[1], min(pad[2], 0.8 * tip_min)) if pad_shape == "box" else (min(pad[0], 0.4 * tip_min),) * 3

    fingers = tuple(FingerSpec(float(angles[i]), 0.0, spread if i > 0 else 0.0, stroke, *shapes[i])
                    for i in range(n))
    spec = GripperSpec(
        seed=seed, stream=stream, family=family, layout=layout, diameter=0.0,
        palm_shape="box" if rng.random() < (0.6 if n == 2 else 0.4) else "cylinder",
        palm_size=(0.0, 0.0, _u(rng, 0.02, 0.06)), link_shape=link_shape, link_thickness=t, link_width=w,
        knuckle_height=_u(rng, 0.01, 0.025), pad_shape=pad_shape, pad_size=pad, couple_fingers=couple,
        couple_spread=couple_spread, curl_ratio=ratio, effort=(_u(rng, 1.0, 20.0), _u(rng, 20.0, 200.0)),
        velocity=(_u(rng, 0.5, 4.0), _u(rng, 0.02, 0.3)), fingers=fingers,
    )
    # With every base on the z axis, where the open pads and tip link origins sit (radially and in z);
    # both spans grow with the radius p of the pads' circle. Keep the nominal diameter, or the nearest
    # one that keeps both within DIAMETER_RANGE, and place the bases so the open pads lie on the circle.
    joints = _build(spec)[0]
    q_open = np.array([[j.open for j in joints]])
    pads = _contacts_world(spec, joints, q_open)[0]
    tips = _tip_poses(joints, q_open, n)[0, :, :3, 3]
    radial0 = np.einsum("fi,fi->f", pads[:, :2], u)
    delta = np.einsum("fi,fi->f", tips[:, :2], u) - radial0
    p = np.linspace(p_closed + 0.02, 0.4, 761)
    pad_span = _spans(p[:, None, None] * u, pads[:, 2])
    tip_span = _spans((p[:, None] + delta)[:, :, None] * u, tips[:, 2])
    lo, hi = DIAMETER_RANGE[0] + 1e-6, DIAMETER_RANGE[1] - 1e-6
    ok = (pad_span >= lo) & (pad_span <= hi) & (tip_span >= lo) & (tip_span <= hi)
    if not ok.any():
        return None
    p_open = float(np.interp(np.clip(nominal, pad_span[ok].min(), pad_span[ok].max()), pad_span, p))
    if family == "parallel":
        fingers = tuple(replace(f, stroke=p_open - p_closed) for f in fingers)
    fingers = tuple(replace(f, radius=float(p_open - radial0[i])) for i, f in enumerate(fingers))
    spec = replace(spec, fingers=fingers)
    diameter = open_span(spec)
    spec = replace(spec, diameter=diameter)

    if family == "revolute":  # curl limits: where the pad first reaches p_closed from the axis
        joints = _build(spec)[0]
        q_max = np.array([0.0 if j.name.endswith("spread") else j.upper for j in joints])
        s = np.linspace(0.0, 1.0, PATH_STEPS)[:, None]
        path = _contacts_world(spec, joints, q_open + s * (q_max - q_open))  # (S, n, 3)
        radial = np.einsum("sfi,fi->sf", path[..., :2], u)
        reached = radial <= p_closed
        if not reached.any(axis=0).all():
            return None
        stop = np.argmax(reached, axis=0)  # (n,) first step within p_closed
        if couple:
            stop[:] = stop[0]
        below = path[..., 2] < spec.palm_size[2] + 0.003
        if any(below[: stop[i] + 1, i].any() for i in range(n)):
            return None  # the pad would dig into the palm before closing
        fingers = tuple(replace(f, curl_close=tuple(
            float(o + s[stop[i], 0] * (c - o)) for o, c in zip(f.curl_open, f.curl_close, strict=True)))
            for i, f in enumerate(fingers))

    # Fingers must not touch at the base; the palm covers every base.
    bases = np.array([[f.radius * np.cos(f.angle), f.radius * np.sin(f.angle)] for f in fingers])
    foot = _knuckle_radius(spec)
    if min(np.linalg.norm(bases[a] - bases[b]) for a, b in combinations(range(n), 2)) < 2.0 * foot + 0.004:
        return None
    margin, h = _u(rng, 0.005, 0.02), spec.palm_size[2]
    if spec.palm_shape == "box":
        half = np.abs(bases).max(axis=0) + foot + margin
        palm = (2.0 * float(half[0]), 2.0 * max(float(half[1]), _u(rng, 0.02, 0.05)), h)
    else:
        rad = float(np.linalg.norm(bases, axis=1).max()) + foot + margin
        palm = (rad, rad, h)
    spec = replace(spec, fingers=fingers, palm_size=palm)

    # The spans the rest of the project checks: pads (the diameter) and tip link origins.
    joints = _build(spec)[0]
    tips = _tip_poses(joints, q_open, n)[0, :, :3, 3]
    lo, hi = DIAMETER_RANGE
    if not (lo <= _max_pair(tips) <= hi and abs(open_span(spec) - diameter) < 1e-9):
        return None
    return spec


def sample_spec(seed: int, stream: int = 0) -> GripperSpec:
    """The gripper number ``seed`` of the random stream ``stream`` (both non-negative integers).

    Its generator is seeded by ``SeedSequence(entropy=stream, spawn_key=(seed,))``, so each gripper is
    reproducible on its own, whatever else is generated.
    """
    if seed < 0 or stream < 0:
        raise ValueError(f"seed and stream must be non-negative, got seed={seed}, stream={stream}")
    rng = np.random.default_rng(np.random.SeedSequence(entropy=stream, spawn_key=(seed,)))
    for _ in range(_MAX_TRIES):
        spec = _draw(rng, seed, stream)
        if spec is not None:
            return spec
    raise RuntimeError(f"no valid gripper after {_MAX_TRIES} draws (seed={seed}, stream={stream})")


# ----------------------------------------------------------------------------------------- URDF
def _f(x: float) -> str:
    s = f"{round(float(x), DECIMALS) + 0.0:.{DECIMALS}f}".rstrip("0").rstrip(".")
    return "0" if s in ("", "-0") else s


def _v(xs: tuple[float, ...] | list[float] | np.ndarray) -> str:
    return " ".join(_f(x) for x in xs)


def _inertial(geoms: list[_Geom]) -> str:
    """Mass, centre of mass and inertia of the union of ``geoms`` (uniform density, overlaps ignored)."""
    masses, centres, inertias = [], [], []
    for shape, (a, b, c), centre in geoms:
        if shape == "box":
            m = DENSITY * a * b * c
            Ii = m / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
        elif shape == "cylinder":
            m = DENSITY * np.pi * a * a * b
            Ii = m * np.array([(3 * a * a + b * b) / 12.0, (3 * a * a + b * b) / 12.0, a * a / 2.0])
        else:
            m = DENSITY * 4.0 / 3.0 * np.pi * a**3
            Ii = np.full(3, 0.4 * m * a * a)
        masses.append(m)
        centres.append(centre)
        inertias.append(np.diag(Ii))
    mass, C = np.array(masses), np.array(centres)
    com = mass @ C / mass.sum()
    d = C - com
    # Parallel axes: I_com = sum I_i + m_i (|d|^2 E - d d^T)
    J = sum(inertias) + np.einsum("k,kij->ij", mass, np.einsum("ki,ki->k", d, d)[:, None, None] * np.eye(3)
                                  - d[:, :, None] * d[:, None, :])
    return (f'<inertial><origin xyz="{_v(com)}" rpy="0 0 0"/><mass value="{_f(mass.sum())}"/>'
            f'<inertia ixx="{_f(J[0, 0])}" ixy="{_f(J[0, 1])}" ixz="{_f(J[0, 2])}" iyy="{_f(J[1, 1])}" '
            f'iyz="{_f(J[1, 2])}" izz="{_f(J[2, 2])}"/></inertial>')


def _geometry(shape: str, size: tuple[float, float, float]) -> str:
    if shape == "box":
        return f'<box size="{_v(size)}"/>'
    if shape == "cylinder":
        return f'<cylinder radius="{_f(size[0])}" length="{_f(size[1])}"/>'
    return f'<sphere radius="{_f(size[0])}"/>'


def to_urdf(spec: GripperSpec, name: str) -> str:
    """The gripper as URDF text: primitives only, a visual and a collision for each, inertials, limits."""
    if not _NAME_RE.match(name):
        raise ValueError(f"robot name {name!r} must be letters, digits, '_', '.' or '-'")
    joints, geoms = _build(spec)
    lines = ['<?xml version="1.0"?>', f'<robot name="{name}">']
    for link, gs in geoms.items():
        lines.append(f'  <link name="{link}">')
        lines.append(f"    {_inertial(gs)}")
        for shape, size, centre in gs:
            body = f'<origin xyz="{_v(centre)}" rpy="0 0 0"/><geometry>{_geometry(shape, size)}</geometry>'
            lines.append(f"    <visual>{body}</visual>")
            lines.append(f"    <collision>{body}</collision>")
        lines.append("  </link>")
    for j in joints:
        effort, velocity = (spec.effort[0], spec.velocity[0]) if j.kind == "revolute" else (
            spec.effort[1], spec.velocity[1])
        lines += [
            f'  <joint name="{j.name}" type="{j.kind}">',
            f'    <parent link="{j.parent}"/><child link="{j.child}"/>',
            f'    <origin xyz="{_v(j.xyz)}" rpy="0 0 {_f(j.yaw)}"/><axis xyz="{_v(j.axis)}"/>',
            f'    <limit lower="{_f(j.lower)}" upper="{_f(j.upper)}" effort="{_f(effort)}" '
            f'velocity="{_f(velocity)}"/>',
        ]
        if j.mimic is not None:
            leader, mult, off = j.mimic
            lines.append(f'    <mimic joint="{leader}" multiplier="{_f(mult)}" offset="{_f(off)}"/>')
        lines.append("  </joint>")
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def gripper_name(seed: int, stream: int = 0) -> str:
    """``proc_00042`` for gripper 42 of stream 0; ``proc7_00042`` for stream 7."""
    return f"proc_{seed:05d}" if stream == 0 else f"proc{stream}_{seed:05d}"


def generate_gripper(seed: int, stream: int = 0) -> tuple[str, str]:
    """(name, URDF text) of gripper ``seed`` of ``stream``; the same as item ``seed`` of
    ``generate_grippers(count, stream)``."""
    name = gripper_name(seed, stream)
    return name, to_urdf(sample_spec(seed, stream), name)


def generate_grippers(count: int, seed: int = 0, *, linkage_share: float = 0.0) -> Iterator[tuple[str, str]]:
    """(name, URDF text) of grippers 0 .. count - 1 of the stream ``seed``.

    Gripper i is seeded by ``SeedSequence(entropy=seed, spawn_key=(i,))``: it does not depend on count.
    With ``linkage_share`` > 0, gripper i is instead a 4-bar linkage gripper
    (:mod:`unigrasp.hands.linkage`) when a draw seeded by ``(seed, i, 2)`` falls below the share; at the
    default 0 the grippers are the historical ones, byte for byte.
    """
    if count < 0:
        raise ValueError(f"count must be non-negative, got {count}")
    if not 0.0 <= linkage_share <= 1.0:
        raise ValueError(f"linkage_share must be in [0, 1], got {linkage_share}")
    for i in range(count):
        if linkage_share > 0.0 and np.random.default_rng(
                np.random.SeedSequence(entropy=seed, spawn_key=(i, 2))).random() < linkage_share:
            from unigrasp.hands.linkage import generate_linkage_gripper

            yield generate_linkage_gripper(i, seed)
        else:
            yield generate_gripper(i, seed)
