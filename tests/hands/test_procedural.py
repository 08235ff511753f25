"""Procedural grippers: reproducible, distinct, loadable by pinocchio, shaped as DESIGN.md section 3 says."""

from __future__ import annotations

import hashlib
from collections import Counter

import numpy as np
import pinocchio as pin
import pytest
import trimesh
from lxml import etree

from unigrasp.hands.sources.linkage import generate_linkage_gripper
from unigrasp.hands.sources.procedural import (
    MANY_FINGER_STREAM,
    generate_gripper,
    generate_grippers,
    gripper_name,
    sample_spec,
    to_urdf,
)
from unigrasp.hands.sources.procedural_spec import (
    CLOSED_GAP_MAX,
    DIAMETER_RANGE,
    MAX_JOINTS,
    GripperSpec,
    closed_configuration,
    open_configuration,
    open_span,
    pad_contacts,
)

N_ALL = 2000
SAMPLE = range(0, N_ALL, 10)  # 200 grippers checked in pinocchio


@pytest.fixture(scope="module")
def specs() -> list[GripperSpec]:
    return [sample_spec(i) for i in range(N_ALL)]


@pytest.fixture(scope="module")
def texts(specs: list[GripperSpec]) -> list[str]:
    return [to_urdf(s, gripper_name(i)) for i, s in enumerate(specs)]


def _q(model: pin.Model, values: dict[str, float]) -> np.ndarray:
    q = np.zeros(model.nq)
    for name, v in values.items():
        q[model.joints[model.getJointId(name)].idx_q] = v
    return q


def _poses(model: pin.Model, q: np.ndarray, links: list[str]) -> list[pin.SE3]:
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return [data.oMf[model.getFrameId(name)] for name in links]


def test_reproducible_and_independent_of_count() -> None:
    assert generate_gripper(42) == generate_gripper(42)
    assert generate_gripper(42)[0] == "proc_00042"
    assert sample_spec(42) == sample_spec(42)
    assert generate_gripper(42)[1] != generate_gripper(43)[1]
    assert generate_gripper(42, stream=1)[1] != generate_gripper(42)[1]
    five = list(generate_grippers(5))
    assert list(generate_grippers(3)) == five[:3]
    assert five[4] == generate_gripper(4)
    assert [n for n, _ in generate_grippers(2, seed=7)] == ["proc7_00000", "proc7_00001"]


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="non-negative"):
        sample_spec(-1)
    with pytest.raises(ValueError, match="robot name"):
        to_urdf(sample_spec(0), 'a"b')
    with pytest.raises(ValueError, match="count"):
        list(generate_grippers(-1))


def test_2000_distinct(specs: list[GripperSpec], texts: list[str]) -> None:
    assert texts[123] == generate_gripper(123)[1]
    assert len({hashlib.sha256(t.encode()).hexdigest() for t in texts}) == N_ALL
    assert len({hash(s.key()) for s in specs}) == N_ALL


def test_distribution(specs: list[GripperSpec]) -> None:
    fingers = Counter(s.n_fingers for s in specs)
    assert set(fingers) == {2, 3} and min(fingers.values()) > 0.3 * N_ALL
    n_joints = np.array([s.n_joints for s in specs])
    n_free = np.array([s.n_independent for s in specs])
    assert n_joints.max() <= MAX_JOINTS and n_free.min() == 1 and n_free.max() == MAX_JOINTS
    assert set(n_free) == set(range(1, MAX_JOINTS + 1))  # every count of the paper's 1 to 12
    assert (n_free < n_joints).mean() > 0.2  # mimic joints in a good share of them
    prismatic = np.array([any(f.stroke > 0 for f in s.fingers) for s in specs])
    revolute = np.array([any(f.curl_open or f.spread > 0 for f in s.fingers) for s in specs])
    assert 0.2 < prismatic.mean() < 0.8
    assert revolute.mean() > 0.2
    assert (prismatic & revolute).any()  # jaws with curl joints on top
    assert any(f.spread > 0 for s in specs for f in s.fingers)
    d = np.array([s.diameter for s in specs])
    assert DIAMETER_RANGE[0] <= d.min() < 0.12 and 0.28 < d.max() <= DIAMETER_RANGE[1]
    assert {s.palm_shape for s in specs} == {"box", "cylinder"}
    assert {s.link_shape for s in specs} == {"box", "cylinder", "capsule"}
    assert {s.pad_shape for s in specs} == {"box", "sphere"}


def test_urdf_structure(specs: list[GripperSpec], texts: list[str]) -> None:
    for i in SAMPLE:
        spec, root = specs[i], etree.fromstring(texts[i].encode())
        links = [link.get("name") for link in root.iter("link")]
        joints = list(root.iter("joint"))
        parents = {j.find("parent").get("link") for j in joints}
        children = {j.find("child").get("link") for j in joints}
        assert set(links) - children == {"palm"}
        leaves = sorted(set(links) - parents)
        assert leaves == [f"finger{k}_tip" for k in range(spec.n_fingers)]
        assert not root.findall(".//mesh") and root.find(".//joint[@type='fixed']") is None
        for link in root.iter("link"):
            vis = [etree.tostring(v.find("geometry")) for v in link.findall("visual")]
            col = [etree.tostring(c.find("geometry")) for c in link.findall("collision")]
            assert vis and vis == col and link.find("inertial") is not None
        for j in joints:
            lim = j.find("limit")
            assert all(lim.get(a) is not None for a in ("lower", "upper", "effort", "velocity"))
            assert float(lim.get("lower")) < float(lim.get("upper"))


def test_pinocchio_loads(specs: list[GripperSpec], texts: list[str]) -> None:
    for i in SAMPLE:
        spec, text = specs[i], texts[i]
        model = pin.buildModelFromXML(text)
        assert model.nq == model.nv == spec.n_joints
        assert set(model.names[1:]) == set(open_configuration(spec))
        assert pin.buildModelFromXML(text, mimic=True).nq == spec.n_independent
        tips = [f.name for f in model.frames if f.type == pin.BODY and f.name.endswith("_tip")]
        assert len(tips) == spec.n_fingers
        assert min(model.inertias[k].mass for k in range(1, model.njoints)) > 0.0
        for k, tip in enumerate(tips):  # each finger is a chain of its own movable joints
            j = model.frames[model.getFrameId(tip)].parentJoint
            while j != 0:
                assert model.names[j].startswith(f"finger{k}_")
                j = model.parents[j]


def test_spans_and_closing(specs: list[GripperSpec], texts: list[str]) -> None:
    lo, hi = DIAMETER_RANGE
    for i in SAMPLE:
        spec = specs[i]
        model = pin.buildModelFromXML(texts[i])
        tips = [f"finger{k}_tip" for k in range(spec.n_fingers)]
        pts, normals = pad_contacts(spec)
        assert np.allclose(normals, [1.0, 0.0, 0.0])
        for values in (open_configuration(spec), closed_configuration(spec)):
            q = _q(model, values)
            assert np.all(q >= model.lowerPositionLimit - 1e-7)
            assert np.all(q <= model.upperPositionLimit + 1e-7)
        oMt = _poses(model, _q(model, open_configuration(spec)), tips)
        origins = np.array([T.translation for T in oMt])
        pads = np.array([T.act(p) for T, p in zip(oMt, pts, strict=True)])
        origin_span = np.linalg.norm(origins[:, None] - origins[None], axis=-1)
        pad_span = np.linalg.norm(pads[:, None] - pads[None], axis=-1).max()
        assert lo <= origin_span.max() <= hi, i
        assert abs(pad_span - spec.diameter) < 1e-5 and abs(open_span(spec) - spec.diameter) < 1e-9
        # Open fingers stand apart: tip links further apart than the fingers are thick.
        assert origin_span[~np.eye(spec.n_fingers, dtype=bool)].min() > 2.0 * spec.link_thickness
        cMt = _poses(model, _q(model, closed_configuration(spec)), tips)
        closed = np.array([T.act(p) for T, p in zip(cMt, pts, strict=True)])
        assert np.linalg.norm(closed[:, :2], axis=1).max() <= CLOSED_GAP_MAX + 1e-6, i
        assert closed[:, 2].min() > spec.palm_size[2]  # in front of the palm


def _primitives(text: str, model: pin.Model, q: np.ndarray) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
    """(finger, shape, size, (4, 4) pose in the palm) of every collision primitive at q."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    out = []
    for link in etree.fromstring(text.encode()).iter("link"):
        T = data.oMf[model.getFrameId(link.get("name"))].homogeneous
        for c in link.findall("collision"):
            g, M = c.find("geometry")[0], T.copy()
            M[:3, 3] += T[:3, :3] @ np.array(c.find("origin").get("xyz").split(), dtype=float)
            dims = g.get("size") or f"{g.get('radius')} {g.get('length') or 0}"
            size = np.array(dims.split(), dtype=float)
            out.append((link.get("name").split("_")[0], g.tag, size, M))
    return out


def _surface(shape: str, size: np.ndarray, M: np.ndarray) -> np.ndarray:
    if shape == "box":
        m = trimesh.creation.box(extents=size)
    elif shape == "cylinder":
        m = trimesh.creation.cylinder(radius=size[0], height=size[1], sections=16)
    else:
        m = trimesh.creation.icosphere(subdivisions=1, radius=size[0])
    return m.subdivide().vertices @ M[:3, :3].T + M[:3, 3]


def _inside(shape: str, size: np.ndarray, M: np.ndarray, pts: np.ndarray, tol: float = 1e-3) -> np.ndarray:
    """(m, 3) points -> (m,) bool: deeper than tol inside the primitive."""
    p = (pts - M[:3, 3]) @ M[:3, :3]
    if shape == "box":
        return np.all(np.abs(p) < 0.5 * size - tol, axis=1)
    if shape == "cylinder":
        return (np.hypot(p[:, 0], p[:, 1]) < size[0] - tol) & (np.abs(p[:, 2]) < 0.5 * size[1] - tol)
    return np.linalg.norm(p, axis=1) < size[0] - tol


def _open_fingers_apart(spec: GripperSpec, text: str) -> bool:
    """No open finger's primitive holds another finger's surface points (palm aside)."""
    model = pin.buildModelFromXML(text)
    prims = [p for p in _primitives(text, model, _q(model, open_configuration(spec))) if p[0] != "palm"]
    surfaces = [_surface(*p[1:]) for p in prims]
    owner = np.concatenate([[p[0]] * len(v) for p, v in zip(prims, surfaces, strict=True)])
    pts = np.concatenate(surfaces)
    return not any(_inside(shape, size, M, pts[owner != finger]).any() for finger, shape, size, M in prims)


def test_open_fingers_do_not_overlap(specs: list[GripperSpec], texts: list[str]) -> None:
    for i in SAMPLE:
        assert _open_fingers_apart(specs[i], texts[i]), i


def test_mimic_limits_consistent(texts: list[str]) -> None:
    coupled = 0
    for i in SAMPLE:
        root = etree.fromstring(texts[i].encode())
        limits = {j.get("name"): (float(j.find("limit").get("lower")), float(j.find("limit").get("upper")))
                  for j in root.iter("joint")}
        for j in root.iter("joint"):
            m = j.find("mimic")
            if m is None:
                continue
            coupled += 1
            leader, mult, off = m.get("joint"), float(m.get("multiplier")), float(m.get("offset"))
            assert root.find(f"joint[@name='{leader}']/mimic") is None  # leaders are independent
            mapped = sorted(mult * np.array(limits[leader]) + off)
            assert np.allclose(mapped, limits[j.get("name")], atol=1e-6)
    assert coupled > 0


def test_all_2000_load_through_the_hand_loader() -> None:
    """Every training gripper becomes a Hand with the fingers and independent joints its spec says."""
    from unigrasp.hands.model.loader import load_hand

    bad = []
    for i, (name, urdf) in enumerate(generate_grippers(2000)):
        spec = sample_spec(i)
        hand = load_hand(urdf.encode(), filename=f"{name}.urdf")
        if (hand.n_fingers, hand.dof) != (spec.n_fingers, spec.n_independent):
            bad.append((name, hand.n_fingers, hand.dof, spec.n_fingers, spec.n_independent))
    assert not bad, bad[:5]


#: The many-finger family's grippers checked (stream MANY_FINGER_STREAM).
MANY = 60


@pytest.fixture(scope="module")
def many() -> list[tuple[GripperSpec, str]]:
    out = []
    for i in range(MANY):
        spec = sample_spec(i, MANY_FINGER_STREAM)
        out.append((spec, to_urdf(spec, gripper_name(i, MANY_FINGER_STREAM))))
    return out


def test_the_streams_before_the_many_finger_family_are_unchanged() -> None:
    """Datasets name procedural grippers by stream and seed: the 2- and 3-finger streams must not move. The
    digest is of streams 0, 7 and 9 (400 each) as they were before the many-finger family was added."""
    h = hashlib.sha256()
    for stream in (0, 7, 9):
        for i in range(400):
            h.update(generate_gripper(i, stream)[1].encode())
    for i in range(50):
        h.update(generate_linkage_gripper(i, 0)[1].encode())
    assert h.hexdigest() == "13269af0b70366c77fe4c9251b17fe0b38daabdb1dbb724e20ba62c8490c344e"
    assert {sample_spec(i, MANY_FINGER_STREAM - 1).n_fingers for i in range(100)} == {2, 3}


def test_the_many_finger_family(many: list[tuple[GripperSpec, str]]) -> None:
    """4 and 5 fingers, a thumb (finger 0) opposing a row side by side; pinocchio reads every one; the open
    span is in the paper's range; closed, every pad reaches the plane across the grasp axis in front of the
    palm; the open fingers' primitives do not overlap; the hand loader finds every finger."""
    from unigrasp.hands.model.loader import load_hand

    lo, hi = DIAMETER_RANGE
    assert Counter(spec.n_fingers for spec, _ in many).keys() == {4, 5}
    assert any(spec.fingers[1].spread > 0 for spec, _ in many) and any(spec.fingers[1].spread == 0 for spec, _ in
                                                                       many)
    for i, (spec, text) in enumerate(many):
        n = spec.n_fingers
        assert spec.layout == "row" and spec.family == "revolute" and spec.n_joints <= MAX_JOINTS
        assert spec.fingers[0].angle == 0.0 and all(f.angle == np.pi for f in spec.fingers[1:])
        lateral = np.array([f.lateral for f in spec.fingers[1:]])
        assert np.all(np.diff(lateral) > 2 * 0.5 * np.hypot(spec.link_thickness, spec.link_width)), i
        model = pin.buildModelFromXML(text)
        tips = [f"finger{k}_tip" for k in range(n)]
        pts, _ = pad_contacts(spec)
        oMt = _poses(model, _q(model, open_configuration(spec)), tips)
        pads = np.array([T.act(p) for T, p in zip(oMt, pts, strict=True)])
        assert abs(np.linalg.norm(pads[:, None] - pads[None], axis=-1).max() - spec.diameter) < 1e-5
        assert lo <= spec.diameter <= hi and abs(open_span(spec) - spec.diameter) < 1e-9
        cMt = _poses(model, _q(model, closed_configuration(spec)), tips)
        closed = np.array([T.act(p) for T, p in zip(cMt, pts, strict=True)])
        assert np.abs(closed[:, 0]).max() <= CLOSED_GAP_MAX + 1e-6, i  # the row's plane: x = 0
        assert closed[:, 2].min() > spec.palm_size[2]
        assert _open_fingers_apart(spec, text), i
        hand = load_hand(text.encode(), filename=f"{gripper_name(i, MANY_FINGER_STREAM)}.urdf")
        assert hand.n_fingers == n and sorted(f.tip_link for f in hand.fingers) == sorted(tips)
