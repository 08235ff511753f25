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

The streams from :data:`MANY_FINGER_STREAM` on draw a third family for 4 and 5 fingers, beyond the paper's:
``revolute`` fingers in the ``row`` layout, a thumb opposing a row of 3 or 4 fingers whose bases sit side by
side (``FingerSpec.lateral``) and curl in parallel planes, as the Inspire, Fourier and PSYONIC hands' do,
each maybe on a spread joint of its own, as the allegro's and the Shadow's.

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
from dataclasses import replace
from itertools import combinations

import numpy as np

from unigrasp.hands.sources.procedural_spec import (
    DIAMETER_RANGE,
    MAX_JOINTS,
    PATH_STEPS,
    FingerSpec,
    GripperSpec,
    build,
    contacts_world,
    knuckle_radius,
    max_pair,
    open_span,
    spans,
    tip_poses,
)
from unigrasp.hands.sources.urdf_text import geometry, inertial, num, vec

_MAX_TRIES = 500
#: Streams from this one on draw the many-finger family: revolute hands with a thumb opposing a row of 3 or
#: 4 fingers side by side (layout "row", 4 or 5 fingers), curling in parallel planes, maybe spreading apart
#: on a joint each. Every stream below it draws the 2- and 3-finger families, byte for byte as before.
MANY_FINGER_STREAM = 100
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.-]*$")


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
    if stream >= MANY_FINGER_STREAM:  # a thumb opposing a row of 3 or 4 fingers side by side
        family, n = "revolute", 4 if rng.random() < 0.5 else 5
        layout, angles = "row", [0.0] + [np.pi] * (n - 1)
    else:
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
    # the row's bases side by side (across the radial direction), a knuckle apart and a little more
    lateral = np.zeros(n)
    if layout == "row":
        gap = float(np.hypot(t, w)) + _u(rng, 0.005, 0.015)
        lateral[1:] = (np.arange(n - 1) - 0.5 * (n - 2)) * gap
    perp = np.stack([-u[:, 1], u[:, 0]], axis=1) * lateral[:, None]  # (n, 2) the bases' lateral offsets
    if rng.random() < 0.6:
        pad_shape, pad = "box", (_u(rng, 0.002, 0.006), w * _u(rng, 0.6, 1.0), _u(rng, 0.01, 0.03))
    else:
        r = min(t, w) * _u(rng, 0.3, 0.6)
        pad_shape, pad = "sphere", (r, r, r)
    nominal = _u(rng, *DIAMETER_RANGE)
    p_open = nominal / max_pair(u)  # radius of the open pads' circle, as if the pads were level
    jam = 0.5 * w / np.sqrt(3.0) + 0.001 if n == 3 else 0.0  # three jaws meet at this radius (a row: none)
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
        elif layout == "row" and rng.random() < 0.5:  # the row's fingers spread apart, each on its own
            spread = np.radians(_u(rng, 5.0, 20.0))
        p4 = [0.2, 0.3, 0.3, 0.2]
        counts = ([int(rng.choice(4, p=p4)) + 1] * n if rng.random() < 0.7
                  else (rng.choice(4, size=n, p=p4) + 1).tolist())
        while sum(counts) + (n - 1 if spread else 0) > MAX_JOINTS:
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

    fingers = tuple(FingerSpec(float(angles[i]), 0.0, spread if i > 0 else 0.0, stroke, *shapes[i],
                               lateral=float(lateral[i])) for i in range(n))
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
    joints = build(spec)[0]
    q_open = np.array([[j.open for j in joints]])
    pads = contacts_world(spec, joints, q_open)[0]
    tips = tip_poses(joints, q_open, n)[0, :, :3, 3]
    radial0 = np.einsum("fi,fi->f", pads[:, :2], u)
    delta = np.einsum("fi,fi->f", tips[:, :2], u) - radial0
    p = np.linspace(p_closed + 0.02, 0.4, 761)
    pad_span = spans(p[:, None, None] * u + perp, pads[:, 2])
    tip_span = spans((p[:, None] + delta)[:, :, None] * u + perp, tips[:, 2])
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
        joints = build(spec)[0]
        q_max = np.array([0.0 if j.name.endswith("spread") else j.upper for j in joints])
        s = np.linspace(0.0, 1.0, PATH_STEPS)[:, None]
        path = contacts_world(spec, joints, q_open + s * (q_max - q_open))  # (S, n, 3)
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
    bases = np.array([[f.radius * np.cos(f.angle), f.radius * np.sin(f.angle)] for f in fingers]) + perp
    foot = knuckle_radius(spec)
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
    joints = build(spec)[0]
    tips = tip_poses(joints, q_open, n)[0, :, :3, 3]
    lo, hi = DIAMETER_RANGE
    if not (lo <= max_pair(tips) <= hi and abs(open_span(spec) - diameter) < 1e-9):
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
def to_urdf(spec: GripperSpec, name: str) -> str:
    """The gripper as URDF text: primitives only, a visual and a collision for each, inertials, limits."""
    if not _NAME_RE.match(name):
        raise ValueError(f"robot name {name!r} must be letters, digits, '_', '.' or '-'")
    joints, geoms = build(spec)
    lines = ['<?xml version="1.0"?>', f'<robot name="{name}">']
    for link, gs in geoms.items():
        lines.append(f'  <link name="{link}">')
        lines.append(f"    {inertial(gs)}")
        for shape, size, centre in gs:
            body = f'<origin xyz="{vec(centre)}" rpy="0 0 0"/><geometry>{geometry(shape, size)}</geometry>'
            lines.append(f"    <visual>{body}</visual>")
            lines.append(f"    <collision>{body}</collision>")
        lines.append("  </link>")
    for j in joints:
        effort, velocity = (spec.effort[0], spec.velocity[0]) if j.kind == "revolute" else (
            spec.effort[1], spec.velocity[1])
        lines += [
            f'  <joint name="{j.name}" type="{j.kind}">',
            f'    <parent link="{j.parent}"/><child link="{j.child}"/>',
            f'    <origin xyz="{vec(j.xyz)}" rpy="0 0 {num(j.yaw)}"/><axis xyz="{vec(j.axis)}"/>',
            f'    <limit lower="{num(j.lower)}" upper="{num(j.upper)}" effort="{num(effort)}" '
            f'velocity="{num(velocity)}"/>',
        ]
        if j.mimic is not None:
            leader, mult, off = j.mimic
            lines.append(f'    <mimic joint="{leader}" multiplier="{num(mult)}" offset="{num(off)}"/>')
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
    (:mod:`unigrasp.hands.sources.linkage`) when a draw seeded by ``(seed, i, 2)`` falls below the share; at the
    default 0 the grippers are the historical ones, byte for byte.
    """
    if count < 0:
        raise ValueError(f"count must be non-negative, got {count}")
    if not 0.0 <= linkage_share <= 1.0:
        raise ValueError(f"linkage_share must be in [0, 1], got {linkage_share}")
    for i in range(count):
        if linkage_share > 0.0 and np.random.default_rng(
                np.random.SeedSequence(entropy=seed, spawn_key=(i, 2))).random() < linkage_share:
            from unigrasp.hands.sources.linkage import generate_linkage_gripper

            yield generate_linkage_gripper(i, seed)
        else:
            yield generate_gripper(i, seed)
