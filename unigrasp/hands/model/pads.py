"""Default contact frames: where on each fingertip the pad is, and its outward normal (DESIGN section 3).

Cost is bounded whatever the mesh sizes: the search runs on a tip mesh of at most PAD_MAX_FACES faces
against at most PAD_MAX_FINGER_POINTS points of the finger's other links.
"""

from __future__ import annotations

import numpy as np
import trimesh

from unigrasp.clouds.fps import farthest_point_sample
from unigrasp.clouds.render import cast_rays
from unigrasp.hands.model.kinematics import KinematicTree
from unigrasp.hands.upload.meshes import nearest_surface_point, simplify

#: A tip face counts as "facing" when its normal is within this angle of the tip's pad direction
#: (:func:`pad_directions`);
#: the second angle is tried when no such face is clear of the finger.
FACING_DEG, WIDE_FACING_DEG = 30.0, 60.0
#: A tip that turns by less than TURN_RAD while it travels TURN_TRAVEL_M closing keeps its orientation
#: (a jaw, a parallelogram finger: it turns about no joint nearer than 1 m).
TURN_RAD, TURN_TRAVEL_M = 0.05, 0.05
#: The pad patch keeps the faces within this angle of its best aligned with the pad direction.
ALIGNED_DEG = 10.0
#: The pad normal averages the patch's face normals within this of the contact.
PATCH_NORMAL_RADIUS_M = 0.005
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
                          pad: trimesh.Trimesh | None = None, direction: np.ndarray | None = None
                          ) -> tuple[np.ndarray, np.ndarray]:
    """The pad of a tip: a point of ``mesh`` and its outward normal, in the mesh frame (see
    :func:`_facing_point`; ``direction`` defaults to the direction towards ``centre``). ``finger`` (V, 3):
    vertices of the finger's other links. Cost is bounded: the search runs on ``pad`` (default
    :func:`pad_mesh`), and a point found on a decimated pad mesh is moved onto the nearest point of
    ``mesh``, its normal kept."""
    pad = pad_mesh(mesh) if pad is None else pad
    if direction is None:
        direction = centre - pad.triangles_center.mean(0)
    direction = np.asarray(direction, dtype=float) / max(float(np.linalg.norm(direction)), 1e-12)
    point, normal = _facing_point(pad, centre, _finger_points(finger, pad), direction)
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


def _facing_point(mesh: trimesh.Trimesh, centre: np.ndarray, finger: np.ndarray | None, direction: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The pad: among the faces whose outward normal is within FACING_DEG of the pad direction and
    that are clear (:func:`_clear_faces`; the tip's own other shapes count), the patch around the
    foremost one along that direction (what touches first when the finger closes on a surface facing
    it); the contact sits in the middle of that patch, not on its edge (:func:`_patch_point`). Tried with
    FACING_DEG, then WIDE_FACING_DEG, then without the clear test; when no face faces the pad
    direction at all, the point nearest ``centre``, normal towards it."""
    cos = mesh.face_normals @ direction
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
            return _patch_point(mesh, facing, direction)
    closest, _, tri = trimesh.proximity.closest_point(mesh, centre[None])
    n = centre - closest[0]
    if np.linalg.norm(n) < 1e-9:  # the centre lies on the tip: use the face normal there
        return closest[0], mesh.face_normals[tri[0]]
    return closest[0], n / np.linalg.norm(n)


def _patch_point(mesh: trimesh.Trimesh, facing: np.ndarray, direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Point and normal in the middle of the pad patch: the ``facing`` faces connected (edge to edge, through
    facing faces) to the foremost one along ``direction``, and of those the ones within ALIGNED_DEG of the
    best aligned with ``direction``. The point is their nearest to their area-weighted centroid; the
    normal, their area-weighted mean normal within PATCH_NORMAL_RADIUS_M of it (a tessellated sphere
    pad's faces each tilt by their facet angle)."""
    is_facing = np.zeros(len(mesh.faces), dtype=bool)
    is_facing[facing] = True
    adj = np.asarray(mesh.face_adjacency).reshape(-1, 2)
    edges = adj[is_facing[adj[:, 0]] & is_facing[adj[:, 1]]]
    labels = np.asarray(trimesh.graph.connected_component_labels(edges, node_count=len(mesh.faces)))
    top = facing[int(np.argmax(mesh.triangles_center[facing] @ direction))]
    patch = facing[labels[facing] == labels[top]]
    # Within the patch, the faces best aligned with the pad direction (all of a flat pad, the pole of a
    # round one, the crest of a curved phalanx).
    angle = np.arccos(np.clip(mesh.face_normals[patch] @ direction, -1.0, 1.0))
    patch = patch[angle <= angle.min() + np.deg2rad(ALIGNED_DEG)]
    area = mesh.area_faces[patch]
    middle = (area @ mesh.triangles_center[patch]) / max(float(area.sum()), 1e-18)
    # trimesh's query (its r-tree costs O(F log F) on at most PAD_MAX_FACES faces)
    sub: trimesh.Trimesh = mesh.submesh([patch], append=True)  # type: ignore[assignment]
    closest, _, _ = trimesh.proximity.closest_point(sub, middle[None])
    point = closest[0]
    dist = np.linalg.norm(mesh.triangles_center[patch] - point, axis=1)
    near = dist < PATCH_NORMAL_RADIUS_M
    near[np.argmin(dist)] = True  # at least the nearest face
    normal = area[near] @ mesh.face_normals[patch[near]]
    return point, normal / max(float(np.linalg.norm(normal)), 1e-12)


def closing_directions(tree: KinematicTree, links: np.ndarray, points: np.ndarray, centre: np.ndarray,
                       x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """How the fingers' tips move when they close, at x0: (k, 3) unit linear directions in the root frame
    and (k,) turns. For a point ``points[k]`` (its link frame) on link ``links[k]`` the closing motion
    is u = J^T (centre - p), the joint motion that brings it towards ``centre`` fastest (J: its Jacobian,
    linear rows Jv, angular Jw); the direction is Jv u (a curling finger's tip moves across the
    phalanx, not towards the centre), and the turn |Jw u| TURN_TRAVEL_M / |Jv u| the angle (rad) the tip
    turns while it travels TURN_TRAVEL_M: 0 for jaws and parallelogram fingers, about 1 for a finger
    curling about a joint 5 cm away. Where the joints cannot move the point (|Jv u| below 1e-9), the
    direction to the centre and turn 0."""
    _, d, turn = _closing_motion(tree, links, points, centre, x0)
    return d, turn


def _closing_motion(tree: KinematicTree, links: np.ndarray, points: np.ndarray, centre: np.ndarray,
                    x0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The points (k, 3) at x0, and :func:`closing_directions`' directions and turns, from one Jacobian pass."""
    p, _, J = tree.point_jacobians(x0[None], links, points)
    p, Jv, Jw = p[0], J[0, :, :3, :], J[0, :, 3:, :]
    to_c = centre - p
    u = np.einsum("kid,ki->kd", Jv, to_c)
    v, w = np.einsum("kid,kd->ki", Jv, u), np.einsum("kid,kd->ki", Jw, u)
    speed = np.linalg.norm(v, axis=1)
    moving = speed > 1e-9
    d = np.where(moving[:, None], v / np.maximum(speed, 1e-12)[:, None], to_c)
    turn = np.where(moving, np.linalg.norm(w, axis=1) * TURN_TRAVEL_M / np.maximum(speed, 1e-12), 0.0)
    return p, d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12), turn


def pad_directions(tree: KinematicTree, links: np.ndarray, points: np.ndarray, centre: np.ndarray,
                   x0: np.ndarray) -> np.ndarray:
    """(k, 3) unit directions, root frame, that each tip's pad faces. A tip that turns as it closes (turn
    of :func:`closing_directions` above TURN_RAD: a curling finger, a jaw with a joint on top) presses
    with the face that leads its motion; a tip that keeps its orientation (jaws, parallelogram fingers)
    meets an object head on, with the face that looks at the grasp centre, whatever arc it travels on."""
    p, closing, turn = _closing_motion(tree, links, points, centre, x0)
    to_c = centre - p
    to_c /= np.maximum(np.linalg.norm(to_c, axis=1, keepdims=True), 1e-12)
    return np.where((turn > TURN_RAD)[:, None], closing, to_c)


def tip_centroids(pads: list[trimesh.Trimesh]) -> np.ndarray:
    """(k, 3) each tip mesh's centroid in its link frame: the centre of mass of a closed mesh, else the
    mean of its face centres (the points the grasp centre and the closing motions are taken from)."""
    return np.stack([pad.center_mass if pad.is_watertight else pad.triangles_center.mean(0) for pad in pads])


def default_contact_frames(tree: KinematicTree, meshes: dict[str, trimesh.Trimesh], tips: list[str],
                           x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """DESIGN section 3 default, from each tip's closing motion: at the central configuration x0, the
    middle of the tip's pad patch facing :func:`pad_directions` (of the tip's centroid, the grasp centre
    being the mean of the tips' centroids), among the faces that the finger's other links and the tip's
    other shapes do not cross; see :func:`_facing_point`.
    Returns (k, 3) offsets and normals in the tip link frames."""
    idx = np.array([tree.link_index(t) for t in tips])
    Ra, pa = tree.link_poses(x0[None])
    Ra, pa = Ra[0], pa[0]
    R, p = Ra[idx], pa[idx]
    pads = [pad_mesh(meshes[t]) for t in tips]  # bounded size: the raw tip only where it is small
    local = tip_centroids(pads)
    centroids = np.einsum("kij,kj->ki", R, local) + p
    centre = centroids.mean(0)
    facing = pad_directions(tree, idx, local, centre, x0)
    offsets, normals = [], []
    for k, t in enumerate(tips):
        chain = tree.ancestors(int(tree.link_joint[idx[k]]))
        others = [n for n in meshes if n != t and tree.link_joint[tree.link_index(n)] >= 0
                  and chain[tree.link_joint[tree.link_index(n)]]]
        world = [meshes[n].vertices @ Ra[tree.link_index(n)].T + pa[tree.link_index(n)] for n in others]
        finger = (np.vstack(world) - p[k]) @ R[k] if world else None  # into the tip frame
        point, normal = _nearest_facing_point(meshes[t], R[k].T @ (centre - p[k]), finger, pads[k],
                                              direction=R[k].T @ facing[k])
        offsets.append(point)
        normals.append(normal / np.linalg.norm(normal))
    return np.array(offsets), np.array(normals)


#: The distal pad point (:func:`distal_pad_offsets`): the pad's face is followed from the contact towards the
#: fingertip's end in DISTAL_STEP_M steps up to DISTAL_MAX_M, while it stays within DISTAL_FLAT_M of the
#: pad's plane with its normal within DISTAL_NORMAL_DEG of the pad normal; the point stays DISTAL_EDGE_M
#: short of where the face ends, and is kept only if that lies at least DISTAL_MIN_SHIFT_M from the contact.
DISTAL_STEP_M, DISTAL_MAX_M = 0.001, 0.04
DISTAL_FLAT_M, DISTAL_NORMAL_DEG = 0.0015, 15.0
DISTAL_EDGE_M, DISTAL_MIN_SHIFT_M = 0.003, 0.003


def end_directions(tree: KinematicTree, tips: list[str], offsets: np.ndarray, normals: np.ndarray,
                   x0: np.ndarray) -> np.ndarray:
    """(k, 3) unit directions, in the tip link frames, from each contact ``offsets`` towards its fingertip's end:
    away from the joint that moves the tip, along the pad's plane (normals (k, 3)), at x0; zero rows where
    there is none (a tip no joint moves, a contact on the joint's line)."""
    out = np.zeros((len(tips), 3))
    idx = np.array([tree.link_index(t) for t in tips])
    R, p = tree.link_poses(x0[None], idx)
    _, pj = tree.joint_poses(x0[None])
    for f in range(len(tips)):  # fingers
        j = int(tree.link_joint[idx[f]])
        if j < 0:
            continue
        n = normals[f] / max(float(np.linalg.norm(normals[f])), 1e-12)
        e = offsets[f] - R[0, f].T @ (pj[0, j] - p[0, f])  # from the moving joint's origin, in the tip frame
        e = e - (e @ n) * n
        if np.linalg.norm(e) >= 1e-6:
            out[f] = e / np.linalg.norm(e)
    return out


def distal_pad_offsets(tree: KinematicTree, meshes: dict[str, trimesh.Trimesh], tips: list[str],
                       offsets: np.ndarray, normals: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """(k, 3) a second contact point per finger, in its tip link frame: on the same pad face as the contact
    ``offsets`` (k, 3) (normals (k, 3)), as far towards the fingertip's end as that face goes flat (see the
    DISTAL_* constants), where a gripper closing on a low object near a table touches it. "Towards the end"
    is away from the joint that moves the tip, along the pad's plane, at x0. A finger whose pad does not
    extend that way (a round tip, a pad at the end already) keeps its contact offset.

    Cost is bounded: a ray per step (at most DISTAL_MAX_M / DISTAL_STEP_M), cast by
    :func:`unigrasp.clouds.render.cast_rays` on the tip mesh of at most PAD_MAX_FACES faces (:func:`pad_mesh`)."""
    out = np.array(offsets, dtype=float)
    ends = end_directions(tree, tips, offsets, normals, x0)
    steps = np.arange(0.0, DISTAL_MAX_M + 1e-12, DISTAL_STEP_M)
    for f, tip in enumerate(tips):
        if tip not in meshes or not ends[f].any():
            continue
        n = normals[f] / max(float(np.linalg.norm(normals[f])), 1e-12)
        e = ends[f]
        mesh = pad_mesh(meshes[tip])
        lift = 0.02  # rays start this far out of the pad's plane and look back into it
        origins = offsets[f] + steps[:, None] * e + lift * n
        ray, face, dist = cast_rays(mesh, origins, np.broadcast_to(-n, origins.shape).copy())
        height = np.full(len(steps), np.inf)  # of each ray's hit above the pad's plane (inf: a miss)
        normal_cos = np.full(len(steps), -1.0)
        height[ray], normal_cos[ray] = lift - dist, mesh.face_normals[face] @ n
        flat = (np.abs(height) <= DISTAL_FLAT_M) & (normal_cos >= np.cos(np.radians(DISTAL_NORMAL_DEG)))
        run = int(np.argmin(flat)) if not flat.all() else len(flat)  # steps along the face from the contact
        if run == 0:
            continue
        shift = steps[run - 1] - DISTAL_EDGE_M
        if shift < DISTAL_MIN_SHIFT_M:
            continue
        i = int(np.argmin(np.abs(steps - shift)))
        out[f] = offsets[f] + steps[i] * e + height[i] * n
    return out


#: The rolled pad frame (:func:`rolled_pad_frames`): the pad normal turned ROLL_DEG towards the fingertip's end;
#: the tip's surface point that faces that way is kept where the surface there faces within ROLL_NORMAL_DEG of
#: it (a round tip) or is an edge at least ROLL_EDGE_MIN_M long (a box pad's end), and lies within
#: ROLL_MAX_SHIFT_M of the contact.
ROLL_DEG = 30.0
ROLL_NORMAL_DEG = 15.0
ROLL_MAX_SHIFT_M = 0.02
#: The vertices within ROLL_TIE_M of the farthest one along the turned normal are where the tip touches a plane
#: of that normal (at most ROLL_TIE_MAX of them); they make an edge where they lie in a band at least
#: ROLL_EDGE_MIN_M long and at most ROLL_EDGE_WIDTH_M wide (a rounded, tessellated edge is a few mm wide),
#: and the point found on it must lie within ROLL_TIE_M of the tip's surface and of that plane.
ROLL_TIE_M = 1e-3
ROLL_TIE_MAX = 512
ROLL_EDGE_MIN_M = 3e-3
ROLL_EDGE_WIDTH_M = 4e-3


def _edge_point(mesh: trimesh.Trimesh, tied: np.ndarray, target: np.ndarray, turned: np.ndarray
                ) -> np.ndarray | None:
    """The point nearest ``target`` of the edge that the vertices ``tied`` (T, 3) make (the segment between the
    two farthest apart, every other within ROLL_EDGE_WIDTH_M of it), or None where they make no edge: a
    corner, a band shorter than ROLL_EDGE_MIN_M, a face, or a point off the surface or below the plane of
    normal ``turned`` the vertices touch (two bumps)."""
    if not 2 <= len(tied) <= ROLL_TIE_MAX:
        return None  # a corner; or so many vertices on one plane that they make a face, not an edge
    d = np.linalg.norm(tied[:, None] - tied[None], axis=-1)
    i, j = np.unravel_index(int(np.argmax(d)), d.shape)
    a, length = tied[i], float(d[i, j])
    if length < ROLL_EDGE_MIN_M:
        return None
    u = (tied[j] - a) / length
    off_line = tied - a - ((tied - a) @ u)[:, None] * u
    if np.linalg.norm(off_line, axis=1).max() > ROLL_EDGE_WIDTH_M:
        return None
    point = a + np.clip((target - a) @ u, 0.0, length) * u
    if (np.linalg.norm(nearest_surface_point(mesh, point)[0] - point) > ROLL_TIE_M
            or point @ turned < (tied @ turned).max() - ROLL_TIE_M):
        return None
    return np.asarray(point, dtype=float)


def rolled_pad_frames(tree: KinematicTree, meshes: dict[str, trimesh.Trimesh], tips: list[str],
                      offsets: np.ndarray, normals: np.ndarray, x0: np.ndarray, angle_deg: float = ROLL_DEG
                      ) -> tuple[np.ndarray, np.ndarray]:
    """(k, 3) offsets and (k, 3) normals, in the tip link frames: per finger, the point where its tip touches
    with the pad normal turned ``angle_deg`` towards the fingertip's end (:func:`end_directions`) -- a round
    tip (a sphere pad, a rounded fingertip) rolls on the surface, a box pad tips onto its end edge, and a
    curling finger that meets the side of an object does so with its pad turned that way.

    The point is where the tip mesh (:func:`pad_mesh`) touches a plane of the turned normal: its vertex
    farthest along it, kept where the mesh's normal there is within ROLL_NORMAL_DEG of it (round), or else
    the point nearest the contact of the edge the farthest vertices make (an edge's normals span its two
    faces', so it touches with any normal between them). A finger whose tip meets that plane at a corner
    only, or farther than ROLL_MAX_SHIFT_M from the contact (a long flat pad), keeps its contact offset and
    normal. Cost: one product over the tip mesh's vertices and one closest-point query per finger."""
    out_p = np.array(offsets, dtype=float)
    out_n = np.array(normals, dtype=float)
    ends = end_directions(tree, tips, offsets, normals, x0)
    a = np.radians(angle_deg)
    for f, tip in enumerate(tips):
        if tip not in meshes or not ends[f].any():
            continue
        n = normals[f] / max(float(np.linalg.norm(normals[f])), 1e-12)
        turned = np.cos(a) * n + np.sin(a) * ends[f]
        turned /= np.linalg.norm(turned)
        mesh = pad_mesh(meshes[tip])
        v = np.asarray(mesh.vertices, dtype=float)
        height = v @ turned
        i = int(np.argmax(height))
        point: np.ndarray | None = v[i]
        if mesh.vertex_normals[i] @ turned < np.cos(np.radians(ROLL_NORMAL_DEG)):
            point = _edge_point(mesh, v[height >= height[i] - ROLL_TIE_M], offsets[f], turned)
        if point is None or np.linalg.norm(point - offsets[f]) > ROLL_MAX_SHIFT_M:
            continue
        out_p[f], out_n[f] = point, turned
    return out_p, out_n
