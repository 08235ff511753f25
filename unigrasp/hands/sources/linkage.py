"""Procedural 4-bar linkage parallel grippers (Robotiq 2F style), written as URDF text.

Each of the two fingers is a parallelogram on the palm: an outer knuckle (the driven joint) and an inner
knuckle beside it, both of length ``knuckle`` and both turning about y, carry the jaw, which hangs on
the outer knuckle's end by a joint that mimics it with multiplier -1, so the jaw keeps its orientation.
URDF is a tree, so the loop stays open: the inner knuckle is a leaf whose end is pinned to the jaw (they
touch at every configuration, as in the real mechanism). The inner knuckle and the right finger's
joints mimic the left outer knuckle: one independent joint. The pad is on the jaw's inner face.

Frames follow :mod:`unigrasp.hands.sources.procedural`: root ``palm`` (its top at z = palm height), fingers
along +z, each finger frame's x pointing at the grasp axis, closing for increasing joint values.
:func:`unigrasp.hands.sources.procedural.generate_grippers` mixes these in with ``linkage_share`` (default 0:
the historical grippers, byte for byte).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from unigrasp.hands.sources.procedural_spec import DIAMETER_RANGE
from unigrasp.hands.sources.urdf_text import inertial, num, vec

_MAX_TRIES = 200


@dataclass(frozen=True)
class LinkageSpec:
    """Sampled parameters of a linkage gripper (metres, radians)."""

    seed: int
    knuckle: float  # length of both knuckles (pivot to pivot)
    spacing: float  # distance between the outer and inner knuckle pivots (inward)
    lower: float  # open knuckle angle (outward, < 0 possible)
    upper: float  # closed knuckle angle
    jaw: float  # jaw height above its pivot
    thickness: float  # bars and jaw plate
    width: float  # along y
    pad: tuple[float, float, float]  # pad box (thickness, width, height) covering the jaw plate's inner face
    radius: float  # outer pivot distance from the grasp axis
    palm_height: float

    def pad_contact(self) -> np.ndarray:
        """(3,) centre of the pad's inner face in the jaw link frame; the pad normal is +x."""
        return np.array([self.spacing + 0.5 * self.thickness + self.pad[0], 0.0, self.jaw - 0.5 * self.pad[2]])

    def pad_box(self) -> tuple[np.ndarray, np.ndarray]:
        """(3,) lower and (3,) upper corner of the pad box in the jaw link frame."""
        x = self.spacing + 0.5 * self.thickness
        return (np.array([x, -0.5 * self.pad[1], self.jaw - self.pad[2]]),
                np.array([x + self.pad[0], 0.5 * self.pad[1], self.jaw]))

    def span(self, q: float) -> float:
        """Distance between the two pads' contact points at knuckle angle q."""
        return 2.0 * (self.radius - self.knuckle * np.sin(q) - self.pad_contact()[0])


def sample_linkage_spec(seed: int, stream: int = 0) -> LinkageSpec:
    """Linkage gripper ``seed`` of ``stream``: seeded by ``SeedSequence(entropy=stream, spawn_key=(seed, 1))``
    (the 1 keeps it apart from :func:`unigrasp.hands.sources.procedural.sample_spec`'s stream)."""
    if seed < 0 or stream < 0:
        raise ValueError(f"seed and stream must be non-negative, got seed={seed}, stream={stream}")
    rng = np.random.default_rng(np.random.SeedSequence(entropy=stream, spawn_key=(seed, 1)))
    for _ in range(_MAX_TRIES):
        t, w = rng.uniform(0.008, 0.014), rng.uniform(0.015, 0.03)
        spec = LinkageSpec(seed=seed, knuckle=rng.uniform(0.04, 0.10), spacing=rng.uniform(0.012, 0.025),
                           lower=rng.uniform(-0.9, -0.3), upper=rng.uniform(0.1, 0.5), jaw=rng.uniform(0.035, 0.06),
                           thickness=t, width=w, pad=(rng.uniform(0.002, 0.005), 0.8 * w, 0.0),
                           radius=0.0, palm_height=rng.uniform(0.02, 0.05))
        spec = LinkageSpec(**{**spec.__dict__, "pad": (spec.pad[0], spec.pad[1], spec.jaw - 0.5 * t)})
        gap = rng.uniform(0.002, 0.008)  # half the pad distance when closed
        radius = gap + spec.knuckle * np.sin(spec.upper) + spec.pad_contact()[0]
        spec = LinkageSpec(**{**spec.__dict__, "radius": float(radius)})
        if DIAMETER_RANGE[0] <= spec.span(spec.lower) <= DIAMETER_RANGE[1]:
            return spec
    raise RuntimeError(f"no valid linkage gripper after {_MAX_TRIES} draws (seed={seed})")


def _box(size: tuple[float, float, float], centre: tuple[float, float, float]) -> str:
    body = f'<origin xyz="{vec(centre)}" rpy="0 0 0"/><geometry><box size="{vec(size)}"/></geometry>'
    return f"    <visual>{body}</visual>\n    <collision>{body}</collision>\n"


def linkage_to_urdf(spec: LinkageSpec, name: str) -> str:
    """The gripper as URDF: palm, and per side an outer knuckle, an inner knuckle and a jaw with its pad."""
    t, w, L, d = spec.thickness, spec.width, spec.knuckle, spec.spacing
    bar = ((t, w, L), (0.0, 0.0, 0.5 * L))
    # the jaw: a bridge from its pivot over the inner knuckle's end, then a plate up to the pad
    bridge = ((d + t, w, t), (0.5 * d, 0.0, 0.0))
    plate = ((t, w, spec.jaw), (d, 0.0, 0.5 * spec.jaw))
    a, b, c = spec.pad
    pad = ((a, b, c), (d + 0.5 * t + 0.5 * a, 0.0, spec.jaw - 0.5 * c))
    half = spec.radius + t
    palm = ((2 * half, max(2 * w, 0.04), spec.palm_height), (0.0, 0.0, 0.5 * spec.palm_height))
    links = {"palm": [palm]}
    lines = ['<?xml version="1.0"?>', f'<robot name="{name}">']
    joints = []
    for i, (side, yaw) in enumerate((("left", np.pi), ("right", 0.0))):
        x0 = spec.radius if side == "left" else -spec.radius
        c, s = np.cos(yaw), np.sin(yaw)
        inner = (x0 + c * d, s * d, spec.palm_height)  # the inner pivot, d towards the axis
        lead = None if i == 0 else "left_outer_knuckle_joint"
        joints += [(f"{side}_outer_knuckle_joint", "palm", f"{side}_outer_knuckle", (x0, 0.0, spec.palm_height),
                    yaw, lead, 1.0),
                   (f"{side}_inner_knuckle_joint", "palm", f"{side}_inner_knuckle", inner, yaw,
                    "left_outer_knuckle_joint", 1.0),
                   (f"{side}_jaw_joint", f"{side}_outer_knuckle", f"{side}_jaw", (0.0, 0.0, L), 0.0,
                    "left_outer_knuckle_joint", -1.0)]
        links[f"{side}_outer_knuckle"] = [bar]
        links[f"{side}_inner_knuckle"] = [bar]
        links[f"{side}_jaw"] = [bridge, plate, pad]
    for link, geoms in links.items():
        prim = [("box", size, centre) for size, centre in geoms]
        lines.append(f'  <link name="{link}">\n    {inertial(prim)}\n'
                     + "".join(_box(size, centre) for size, centre in geoms) + "  </link>")
    for jname, parent, child, xyz, yaw, leader, mult in joints:
        lo, hi = (spec.lower, spec.upper) if mult > 0 else (-spec.upper, -spec.lower)
        mimic = f'\n    <mimic joint="{leader}" multiplier="{num(mult)}" offset="0"/>' if leader else ""
        lines.append(f'  <joint name="{jname}" type="revolute">\n    <parent link="{parent}"/><child link="{child}"/>\n'
                     f'    <origin xyz="{vec(xyz)}" rpy="0 0 {num(yaw)}"/><axis xyz="0 1 0"/>\n'
                     f'    <limit lower="{num(lo)}" upper="{num(hi)}" effort="10" velocity="1"/>{mimic}\n  </joint>')
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def linkage_gripper_name(seed: int, stream: int = 0) -> str:
    """``link_00042`` for linkage gripper 42 of stream 0; ``link7_00042`` for stream 7."""
    return f"link_{seed:05d}" if stream == 0 else f"link{stream}_{seed:05d}"


def generate_linkage_gripper(seed: int, stream: int = 0) -> tuple[str, str]:
    """(name, URDF text) of linkage gripper ``seed`` of ``stream``."""
    name = linkage_gripper_name(seed, stream)
    return name, linkage_to_urdf(sample_linkage_spec(seed, stream), name)
