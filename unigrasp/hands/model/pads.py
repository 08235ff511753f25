"""Default contact frames: where on each fingertip the pad is, and its outward normal (DESIGN section 3).

Cost is bounded whatever the mesh sizes: the search runs on a tip mesh of at most PAD_MAX_FACES faces
against at most PAD_MAX_FINGER_POINTS points of the finger's other links.
"""

from __future__ import annotations

import numpy as np
import trimesh

from unigrasp.clouds.fps import farthest_point_sample
from unigrasp.hands.model.kinematics import KinematicTree
from unigrasp.hands.upload.meshes import nearest_surface_point, simplify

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
