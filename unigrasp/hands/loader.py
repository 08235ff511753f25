"""Load a hand from a bundle: cut it out of an arm, lock or drop parts, find its fingers and tip frames.

Pipeline: bundle -> :func:`parse_description` (URDF text + geometry + couplings, for URDF and MJCF
alike) -> edits of the URDF tree (``root_link`` subtree, ``drop_links``, ``lock_joints``) ->
pinocchio model -> :func:`compile_tree` -> fingers, contact frames -> :class:`Hand`.

Couplings: URDF ``<mimic>`` tags and MJCF joint equalities are read by the parser; tags naming a
joint that does not exist are dropped with a warning (vendor files do this); ``options.couplings``
adds to or overrides them. We build pinocchio without its own mimic handling and apply the
couplings as ``q = A x + b`` in :class:`KinematicTree`; the tests check the result against
pinocchio's mimic model where pinocchio accepts the file.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
import trimesh
from lxml import etree
from scipy.spatial import cKDTree

from unigrasp.clouds.fps import farthest_point_sample
from unigrasp.constants import HAND_SEED, MAX_FINGERS
from unigrasp.errors import HandFormatError
from unigrasp.geometry import axis_angle_matrix, homogeneous, matrix_rpy, rpy_matrix
from unigrasp.hands.bundle import Bundle, BundleLimits, open_bundle
from unigrasp.hands.description import Description, parse_description
from unigrasp.hands.hand import Finger, Hand, JointInfo
from unigrasp.hands.kinematics import KinematicTree, compile_tree
from unigrasp.hands.meshes import nearest_surface_point, simplify

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ContactFrameSpec:
    """A user-given contact frame on a tip link: point and outward pad normal, in the link frame."""

    offset: tuple[float, float, float]
    normal: tuple[float, float, float]


@dataclass(frozen=True)
class HandOptions:
    """What the user may say about a hand (API.md ``options``), plus catalog-only edits."""

    name: str | None = None
    fingers: tuple[str, ...] | None = None
    finger_names: tuple[str, ...] | None = None
    root_link: str | None = None
    contact_frames: Mapping[str, ContactFrameSpec] = field(default_factory=dict)
    couplings: Mapping[str, tuple[str, float, float]] = field(default_factory=dict)
    drop_links: tuple[str, ...] = ()
    lock_joints: Mapping[str, float] = field(default_factory=dict)


def options_from_api(obj: Mapping[str, object]) -> HandOptions:
    """HandOptions from API.md ``options`` JSON: ``{"name", "fingers", "root_link", "contact_frames"}``.

    Raises HandFormatError naming the field that is wrong; unknown keys are refused.
    """
    known = {"name", "fingers", "root_link", "contact_frames"}
    extra = sorted(set(obj) - known)
    if extra:
        raise HandFormatError(f"options has unknown keys {extra}; known keys are {sorted(known)}")
    name, fingers, root_link = obj.get("name"), obj.get("fingers"), obj.get("root_link")
    if name is not None and not isinstance(name, str):
        raise HandFormatError("options.name must be a string")
    if root_link is not None and not isinstance(root_link, str):
        raise HandFormatError("options.root_link must be a link name")
    if fingers is not None and (not isinstance(fingers, list | tuple) or not all(isinstance(f, str) for f in fingers)):
        raise HandFormatError("options.fingers must be a list of tip link names")
    raw = obj.get("contact_frames") or {}
    if not isinstance(raw, Mapping):
        raise HandFormatError("options.contact_frames must map a tip link to {offset, normal}")
    frames = {}
    for link, spec in raw.items():
        try:
            offset = tuple(float(v) for v in spec["offset"])
            normal = tuple(float(v) for v in spec["normal"])
        except (KeyError, TypeError, ValueError):
            raise HandFormatError(f"options.contact_frames[{link!r}] must be {{offset: [x, y, z], "
                                  "normal: [x, y, z]}") from None
        if len(offset) != 3 or len(normal) != 3:
            raise HandFormatError(f"options.contact_frames[{link!r}]: offset and normal take 3 numbers each")
        frames[str(link)] = ContactFrameSpec((offset[0], offset[1], offset[2]), (normal[0], normal[1], normal[2]))
    return HandOptions(name=name, fingers=tuple(fingers) if fingers else None, root_link=root_link,
                       contact_frames=frames)


# ------------------------------------------------------------------------- URDF tree edits
def _joint_motion(j: etree._Element, value: float) -> np.ndarray:
    """(4, 4) motion of a URDF joint element at ``value`` (rotation about, or travel along, its axis)."""
    axis_el = j.find("axis")
    axis = np.array([float(v) for v in axis_el.get("xyz", "1 0 0").split()]) if axis_el is not None else (
        np.array([1.0, 0.0, 0.0])
    )
    axis = axis / np.linalg.norm(axis)
    if j.get("type") == "prismatic":
        return homogeneous(np.eye(3), axis * value)
    return homogeneous(axis_angle_matrix(axis, value), np.zeros(3))


def _set_origin(j: etree._Element, T: np.ndarray) -> None:
    o = j.find("origin")
    if o is None:
        o = etree.SubElement(j, "origin")
    o.set("xyz", " ".join(f"{v:.17g}" for v in T[:3, 3]))
    o.set("rpy", " ".join(f"{v:.17g}" for v in matrix_rpy(T[:3, :3])))


def edit_tree(
    desc: Description, root_link: str, drop_links: tuple[str, ...], lock: dict[str, float]
) -> tuple[str, set[str]]:
    """Apply the subtree cut, link drops and joint locks to the URDF text.

    Returns the new URDF text and the set of links kept.
    """
    root = etree.fromstring(desc.urdf.encode())
    links = {el.get("name"): el for el in root.findall("link")}
    joints = root.findall("joint")
    if root_link not in links:
        raise HandFormatError(f"root_link {root_link!r} is not a link of this hand; links are {sorted(links)}")
    for name in drop_links:
        if name not in links:
            raise HandFormatError(f"drop_links names {name!r}, which is not a link")
    drop_links = tuple(desc.chain_top.get(name, name) for name in drop_links)
    children: dict[str, list[etree._Element]] = {}
    for j in joints:
        children.setdefault(j.find("parent").get("link"), []).append(j)
    keep: set[str] = set()
    stack = [root_link]
    while stack:
        link = stack.pop()
        if link in drop_links:
            continue
        keep.add(link)
        stack += [j.find("child").get("link") for j in children.get(link, [])]
    jnames = {j.get("name"): j for j in joints}
    for name in lock:
        if name not in jnames:
            raise HandFormatError(f"lock_joints names {name!r}, which is not a joint")
    for j in joints:
        if j.find("parent").get("link") not in keep or j.find("child").get("link") not in keep:
            root.remove(j)
            continue
        if j.get("name") in lock and j.get("type") != "fixed":
            o = j.find("origin")
            rpy = np.array([float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()])
            xyz = np.array([float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()])
            T = homogeneous(rpy_matrix(rpy), xyz)
            _set_origin(j, T @ _joint_motion(j, lock[j.get("name")]))
            j.set("type", "fixed")
            for tag in ("axis", "limit", "mimic", "dynamics", "safety_controller"):
                for el in j.findall(tag):
                    j.remove(el)
    for name, el in links.items():
        if name not in keep:
            root.remove(el)
    return etree.tostring(root, encoding="unicode"), keep


Coupling = tuple[str, float, float]


def _resolve_couplings(raw: dict[str, Coupling], movable: set[str], warnings: list[str]) -> dict[str, Coupling]:
    """Drop couplings to joints that the cut, drops or locks removed (appending a warning), and flatten
    chains f -> l -> m into f -> m."""
    out = {}
    for f, (leader, m, o) in raw.items():
        if f not in movable:
            continue
        if leader not in movable:
            warnings.append(f"coupling {f} -> {leader} dropped: {leader} is not a movable joint of this hand "
                            f"(cut, dropped or locked); {f} moves on its own")
            log.warning("%s", warnings[-1])
            continue
        seen = {f}
        while leader in raw and raw[leader][0] in movable:
            if leader in seen:
                raise HandFormatError(f"mimic joints form a cycle through {leader}")
            seen.add(leader)
            l2, m2, o2 = raw[leader]
            leader, m, o = l2, m * m2, m * o2 + o
        if leader == f:
            raise HandFormatError(f"joint {f} mimics itself")
        out[f] = (leader, m, o)
    return out


# ------------------------------------------------------------------------- fingers and tips
def _link_area(mesh: trimesh.Trimesh | None) -> float:
    return 0.0 if mesh is None else float(mesh.area)


#: Two links closer than this (surface samples) at the central configuration are pinned together.
PIN_TOL_M = 0.003
#: Surface samples per link for the pin test (bounded whatever the mesh size).
PIN_SAMPLES = 1024


def _samples(mesh: trimesh.Trimesh, R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(PIN_SAMPLES, 3) seeded area-weighted surface samples of a link mesh, posed by (R, p)."""
    pts, _ = trimesh.sample.sample_surface(mesh, PIN_SAMPLES, seed=HAND_SEED)
    return np.asarray(pts) @ R.T + p


def linkage_links(tree: KinematicTree, meshes: dict[str, trimesh.Trimesh],
                  chains: list[tuple[str, tuple[str, ...]]]) -> set[str]:
    """Leaf links that close a linkage rather than press: the inner knuckles of a 4-bar finger.

    A leaf chain K is one when (1) every joint of its own (not shared with the chain F below) is a mimic
    follower, so it adds no motion of its own; (2) another leaf chain F is driven by the same independent
    joints and is longer (F's tip is distal, K's is not); and (3) K's leaf is pinned to a link of F's own
    part: within PIN_TOL_M of it at the central configuration (the loop closure URDF cannot write).
    """
    driven = {name: frozenset(np.flatnonzero(np.abs(tree.A[i]) > 0).tolist())
              for i, name in enumerate(tree.joint_names)}
    followers = set(tree.joint_names) - set(tree.independent)
    x0 = 0.5 * (tree.lower + tree.upper)
    R, p = tree.link_poses(x0[None])
    out: set[str] = set()
    for tip_k, ck in chains:
        for tip_f, cf in chains:
            own = [j for j in ck if j not in cf]
            own_f = [j for j in cf if j not in ck]
            if tip_f == tip_k or len(cf) <= len(ck) or not own or not set(own) <= followers:
                continue
            if not frozenset().union(*(driven[j] for j in own)) <= frozenset().union(*(driven[j] for j in cf)):
                continue
            f_links = [n for n, lj in zip(tree.link_names, tree.link_joint, strict=True)
                       if lj >= 0 and tree.joint_names[lj] in own_f and n in meshes]
            if tip_k not in meshes or not f_links:
                continue
            ik = tree.link_index(tip_k)
            pk = _samples(meshes[tip_k], R[0, ik], p[0, ik])
            for n in f_links:
                i = tree.link_index(n)
                if cKDTree(_samples(meshes[n], R[0, i], p[0, i])).query(pk)[0].min() < PIN_TOL_M:
                    out.add(tip_k)
                    break
    return out


def find_fingers(tree: KinematicTree, meshes: dict[str, trimesh.Trimesh], depth: dict[str, int],
                 chosen: tuple[str, ...] | None) -> list[tuple[str, tuple[str, ...]]]:
    """Fingers as (tip link, movable joints root->tip).

    Automatic rule (docs/design-notes.md): one finger per leaf of the movable-joint tree, its tip the
    deepest link moved by that joint carrying geometry, except leaves that close a linkage
    (:func:`linkage_links`). ``chosen`` names tip links (any link moved by a joint) in order.
    """
    def chain(j: int) -> tuple[str, ...]:
        mask = tree.ancestors(j)
        return tuple(n for n, m in zip(tree.joint_names, mask, strict=True) if m)

    if chosen:
        out = []
        for link in chosen:
            i = tree.link_index(link)
            out.append((link, chain(int(tree.link_joint[i]))))
        return out
    has_child = np.zeros(tree.n, dtype=bool)
    has_child[tree.parent[tree.parent >= 0]] = True
    out = []
    for j in np.flatnonzero(~has_child):
        moved = [n for n, lj in zip(tree.link_names, tree.link_joint, strict=True) if lj == j and n in meshes]
        if not moved:
            continue
        tip = max(moved, key=lambda n: (depth.get(n, 0), _link_area(meshes.get(n))))
        out.append((tip, chain(int(j))))
    closing = linkage_links(tree, meshes, out) if len(out) > 2 else set()
    out = [(t, c) for t, c in out if t not in closing]
    if len(out) > MAX_FINGERS:
        raise HandFormatError(
            f"this hand has {len(out)} finger chains ({[t for t, _ in out]}); name at most {MAX_FINGERS} "
            "fingertip links in options.fingers"
        )
    return out


def _link_depths(urdf: str) -> dict[str, int]:
    root = etree.fromstring(urdf.encode())
    parent = {j.find("child").get("link"): j.find("parent").get("link") for j in root.findall("joint")}
    depth: dict[str, int] = {}

    def d(link: str) -> int:
        if link not in depth:
            depth[link] = 0 if link not in parent else d(parent[link]) + 1
        return depth[link]

    for el in root.findall("link"):
        d(el.get("name"))
    return depth


#: A tip face counts as "facing the grasp centre" when its normal is within this angle of the
#: direction to the centre; the second angle is tried when no such face is clear of the finger.
FACING_DEG, WIDE_FACING_DEG = 30.0, 60.0
#: A pad face is "clear" when no other link of its finger within PAD_CLEAR_RADIUS_M sticks out past its
#: plane by more than PAD_CLEAR_TOL_M (else pressing the pad on a surface pushes that link into it).
PAD_CLEAR_RADIUS_M, PAD_CLEAR_TOL_M = 0.03, 0.002
#: Registration cost is bounded by these, whatever the mesh sizes (issue 8): a pad is looked for on at
#: most PAD_MAX_FACES faces of its tip (a larger tip mesh is quadric-decimated to that many first) and
#: tested against at most PAD_MAX_FINGER_POINTS vertices of the finger's other links (farthest-point
#: samples, which keep the protruding corners first). Every catalog hand is under both.
PAD_MAX_FACES, PAD_MAX_FINGER_POINTS = 4096, 2048
#: The clear test runs on blocks of faces x points of at most this many pairs (8 bytes each, a few arrays).
PAD_BLOCK_PAIRS = 1 << 21


def _clear_faces(centres: np.ndarray, normals: np.ndarray, finger: np.ndarray) -> np.ndarray:
    """(F,) bool: no finger point within PAD_CLEAR_RADIUS_M of a face centre lies more than
    PAD_CLEAR_TOL_M outside its plane. centres, normals : (F, 3); finger : (V, 3). Memory is
    O(PAD_BLOCK_PAIRS): the (F, V) distances and heights are built block by block with matrix products."""
    clear = np.ones(len(centres), dtype=bool)
    v2 = np.einsum("vi,vi->v", finger, finger)
    step = max(1, PAD_BLOCK_PAIRS // max(len(finger), 1))
    for a in range(0, len(centres), step):
        c, n = centres[a:a + step], normals[a:a + step]
        out = n @ finger.T - np.einsum("fi,fi->f", n, c)[:, None]  # (b, V) height above each face plane
        near = v2[None] + np.einsum("fi,fi->f", c, c)[:, None] - 2.0 * (c @ finger.T) < PAD_CLEAR_RADIUS_M**2
        clear[a:a + step] = ~np.any(near & (out > PAD_CLEAR_TOL_M), axis=1)
    return clear


def _finger_points(finger: np.ndarray | None, mesh: trimesh.Trimesh) -> np.ndarray | None:
    """The finger points that can matter: within PAD_CLEAR_RADIUS_M of the tip's box, at most
    PAD_MAX_FINGER_POINTS of them (farthest-point samples)."""
    if finger is None or not len(finger):
        return None
    lo, hi = mesh.bounds
    gap = np.maximum(np.maximum(lo - finger, finger - hi), 0.0)
    finger = finger[np.einsum("vi,vi->v", gap, gap) < PAD_CLEAR_RADIUS_M**2]
    if len(finger) > PAD_MAX_FINGER_POINTS:
        finger = finger[farthest_point_sample(finger, PAD_MAX_FINGER_POINTS)]
    return finger if len(finger) else None


def pad_mesh(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The tip mesh the pad is looked for on: itself, or a quadric decimation to PAD_MAX_FACES faces."""
    if len(mesh.faces) <= PAD_MAX_FACES:
        return mesh
    return simplify(mesh, PAD_MAX_FACES)


def _nearest_facing_point(mesh: trimesh.Trimesh, centre: np.ndarray, finger: np.ndarray | None = None,
                          pad: trimesh.Trimesh | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Point of ``mesh`` nearest ``centre`` among the faces that face it, and that face's normal.

    The plain nearest point often lands on an edge of a pad (the normal then points diagonally); the
    faces whose outward normal looks at the centre are the pad. ``finger`` (V, 3): vertices of the
    finger's other links; faces whose plane they cross nearby are skipped (FACING_DEG, then
    WIDE_FACING_DEG), then the plain facing rule, then the nearest point of the whole mesh, normal
    towards the centre. All in the mesh frame; centre : (3,). Cost is bounded: the search runs on
    ``pad`` (default :func:`pad_mesh`), and a point found on a decimated pad mesh is moved onto the
    nearest point of ``mesh``, its normal kept.
    """
    pad = pad_mesh(mesh) if pad is None else pad
    point, normal = _facing_point(pad, centre, _finger_points(finger, pad))
    if pad is not mesh:
        point = nearest_surface_point(mesh, point)[0]
    return point, normal


#: A tip mesh made of more separate shapes than this is one shape for the pad test (a triangle soup).
MAX_TIP_SHAPES = 16


def _shape_labels(mesh: trimesh.Trimesh) -> np.ndarray:
    """(F,) int: which separate shape (connected set of faces) each face belongs to; all 0 for one shape
    or for a soup of more than MAX_TIP_SHAPES pieces."""
    labels = np.asarray(trimesh.graph.connected_component_labels(mesh.face_adjacency, node_count=len(mesh.faces)))
    if labels.max() >= MAX_TIP_SHAPES:
        return np.zeros(len(mesh.faces), dtype=int)
    return labels.astype(int)


def _facing_point(mesh: trimesh.Trimesh, centre: np.ndarray, finger: np.ndarray | None
                  ) -> tuple[np.ndarray, np.ndarray]:
    to_c = centre - mesh.triangles_center
    dist = np.linalg.norm(to_c, axis=1)
    cos = np.einsum("fi,fi->f", mesh.face_normals, to_c) / np.maximum(dist, 1e-12)
    clear = np.ones(len(cos), dtype=bool)
    wide = np.flatnonzero(cos > np.cos(np.deg2rad(WIDE_FACING_DEG)))  # the only faces the test decides
    # The tip's own other shapes count as much as the finger's other links: a capsule carrying a pad box
    # must press with the box, not with the capsule face the box sticks out past.
    shape = _shape_labels(mesh)
    for label in np.unique(shape[wide]):
        faces = wide[shape[wide] == label]
        own = mesh.vertices[np.unique(mesh.faces[shape != label])] if shape.max() > 0 else np.zeros((0, 3))
        others = own if finger is None else np.vstack([finger, own])
        others = _finger_points(others, mesh)
        if others is not None:
            clear[faces] = _clear_faces(mesh.triangles_center[faces], mesh.face_normals[faces], others)
    for deg, need_clear in ((FACING_DEG, True), (WIDE_FACING_DEG, True), (FACING_DEG, False)):
        facing = np.flatnonzero((cos > np.cos(np.deg2rad(deg))) & (clear | (not need_clear)))
        if len(facing):
            # trimesh's query (its r-tree costs O(F log F) on at most PAD_MAX_FACES faces): on an edge
            # it picks among the faces that share it in its own order, which the catalog's pads keep
            sub: trimesh.Trimesh = mesh.submesh([facing], append=True)  # type: ignore[assignment]
            closest, _, tri = trimesh.proximity.closest_point(sub, centre[None])
            return closest[0], sub.face_normals[tri[0]]
    closest, _, tri = trimesh.proximity.closest_point(mesh, centre[None])
    n = centre - closest[0]
    if np.linalg.norm(n) < 1e-9:  # the centre lies on the tip: use the face normal there
        return closest[0], mesh.face_normals[tri[0]]
    return closest[0], n / np.linalg.norm(n)


def default_contact_frames(tree: KinematicTree, meshes: dict[str, trimesh.Trimesh], tips: list[str],
                           x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """DESIGN section 3 default: at the central configuration x0, the point of each tip's surface nearest
    the grasp centre (mean of the tips' surface centroids), normal towards it -- taken among the faces
    that face the centre and that the finger's other links do not cross (the pad), see
    :func:`_nearest_facing_point`. Returns (k, 3) offsets and normals in the tip link frames."""
    idx = np.array([tree.link_index(t) for t in tips])
    Ra, pa = tree.link_poses(x0[None])
    Ra, pa = Ra[0], pa[0]
    R, p = Ra[idx], pa[idx]
    pads = [pad_mesh(meshes[t]) for t in tips]  # bounded size: the raw tip only where it is small
    centroids = np.stack([R[k] @ pad.triangles_center.mean(0) + p[k] if not pad.is_watertight
                          else R[k] @ pad.center_mass + p[k] for k, pad in enumerate(pads)])
    centre = centroids.mean(0)
    offsets, normals = [], []
    for k, t in enumerate(tips):
        chain = tree.ancestors(int(tree.link_joint[idx[k]]))
        others = [n for n in meshes if n != t and tree.link_joint[tree.link_index(n)] >= 0
                  and chain[tree.link_joint[tree.link_index(n)]]]
        world = [meshes[n].vertices @ Ra[tree.link_index(n)].T + pa[tree.link_index(n)] for n in others]
        finger = (np.vstack(world) - p[k]) @ R[k] if world else None  # into the tip frame
        point, normal = _nearest_facing_point(meshes[t], R[k].T @ (centre - p[k]), finger, pads[k])
        offsets.append(point)
        normals.append(normal / np.linalg.norm(normal))
    return np.array(offsets), np.array(normals)


# ------------------------------------------------------------------------- entry point
def _build_model(urdf: str) -> pin.Model:
    try:
        return pin.buildModelFromXML(urdf)
    except (RuntimeError, ValueError) as e:
        raise HandFormatError(f"pinocchio could not read the hand description: {e}") from None


def _link_meshes(desc: Description, keep: set[str]) -> dict[str, trimesh.Trimesh]:
    out: dict[str, trimesh.Trimesh] = {}
    for link, geoms in desc.geometry.items():
        if link not in keep or not geoms:
            continue
        chosen = [g for g in geoms if g.collision] or [g for g in geoms if not g.collision]
        parts = [mesh for mesh in (g.to_trimesh() for g in chosen) if len(mesh.faces)]
        if parts:
            out[link] = trimesh.util.concatenate(parts) if len(parts) > 1 else parts[0]  # type: ignore[assignment]
    return out


def load_hand(
    source: Bundle | Path | str | bytes,
    options: HandOptions | None = None,
    *,
    filename: str | None = None,
    limits: BundleLimits | None = None,
) -> Hand:
    """Load a hand from a bundle, a file path (URDF, MJCF, .zip, .tar.gz) or uploaded bytes."""
    options = options or HandOptions()
    if isinstance(source, Bundle):
        return _load(source, options)
    with open_bundle(Path(source) if isinstance(source, str) else source, filename, limits=limits) as bundle:
        return _load(bundle, options)


def _load(bundle: Bundle, options: HandOptions) -> Hand:
    desc = parse_description(bundle)
    root_link = options.root_link or desc.root_link
    urdf, keep = edit_tree(desc, root_link, tuple(options.drop_links), dict(options.lock_joints))
    model = _build_model(urdf)
    movable = {model.names[i] for i in range(1, model.njoints)}
    raw = dict(desc.couplings)
    for f, c in options.couplings.items():
        if f not in movable or c[0] not in movable:
            raise HandFormatError(f"coupling {f} -> {c[0]} names a joint that is not movable in this hand")
        raw[f] = (str(c[0]), float(c[1]), float(c[2]))
    warnings = list(desc.warnings)
    couplings = _resolve_couplings(raw, movable, warnings)
    tree = compile_tree(model, root_link, couplings)
    meshes = _link_meshes(desc, keep)
    if not meshes:
        raise HandFormatError("the hand has no collision or visual geometry")
    depth = _link_depths(urdf)
    fingers = find_fingers(tree, meshes, depth, options.fingers)
    if len(fingers) < 2:
        raise HandFormatError(
            f"a hand needs at least 2 contact fingers (chains of movable joints ending in a link with "
            f"geometry); found {len(fingers)}: check joint types and that fingertip links have geometry"
        )
    tips = [t for t, _ in fingers]
    missing = [t for t in tips if t not in meshes and t not in options.contact_frames]
    if missing:
        raise HandFormatError(f"fingertip links {missing} have no geometry: give them contact_frames")
    x0 = 0.5 * (tree.lower + tree.upper)
    auto_tips = [t for t in tips if t in meshes]
    offsets = np.zeros((len(tips), 3))
    normals = np.zeros((len(tips), 3))
    if auto_tips:
        o, n = default_contact_frames(tree, meshes, auto_tips, x0)
        for k, t in enumerate(auto_tips):
            offsets[tips.index(t)], normals[tips.index(t)] = o[k], n[k]
    for link, spec in options.contact_frames.items():
        if link not in tips:
            raise HandFormatError(f"contact_frames names {link!r}, which is not a fingertip link ({tips})")
        nrm = np.asarray(spec.normal, dtype=float)
        if not np.all(np.isfinite(nrm)) or np.linalg.norm(nrm) < 1e-9:
            raise HandFormatError(f"contact_frames[{link!r}].normal must be a non-zero vector")
        offsets[tips.index(link)] = spec.offset
        normals[tips.index(link)] = nrm / np.linalg.norm(nrm)
    names = list(options.finger_names) if options.finger_names else tips
    if len(names) != len(fingers):
        raise HandFormatError(f"finger_names has {len(names)} names for {len(fingers)} fingers")
    joint_types = desc.joint_types
    jinfo = []
    for i, j in enumerate(tree.joint_names):
        jtype = joint_types.get(j) or ("prismatic" if tree.prismatic[i] else "revolute")
        if j in couplings:
            leader, mult, off = couplings[j]
            k = tree.independent.index(leader)
            lo, hi = sorted((mult * float(tree.lower[k]) + off, mult * float(tree.upper[k]) + off))
            jinfo.append(JointInfo(j, jtype, lo, hi, (leader, mult, off)))
        else:
            k = tree.independent.index(j)
            jinfo.append(JointInfo(j, jtype, float(tree.lower[k]), float(tree.upper[k]), None))
    return Hand(
        name=options.name or bundle.description.stem,
        format=desc.format,
        tree=tree,
        fingers=[Finger(nm, t, ch) for nm, (t, ch) in zip(names, fingers, strict=True)],
        tip_links=np.array([tree.link_index(t) for t in tips]),
        tip_offsets=offsets,
        tip_normals=normals,
        link_meshes=meshes,
        joints=jinfo,
        palm_link=root_link,
        urdf=urdf,
        info={"warnings": warnings},
    )
