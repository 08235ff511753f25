"""Putting an object on the table: mesh defects, the most probable stable pose, the scales.

The table frame: the table is the plane z = 0, z up; the object rests on it (min z = 0) in the stable
pose that trimesh's quasi-static analysis finds most probable (deterministic: no centre-of-mass noise),
with its centre of mass above the origin. Instances are uniform scalings of that rest mesh about the
origin, so every scale rests in the same pose.

The centre of mass assumes uniform density. Bullet's random_urdfs meshes are unions of overlapping
convex pieces; trimesh sums the pieces' volume integrals, so overlaps count twice. That is a small bias
of the centre of mass, and the same centre is used for the pose and for every stability check.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import ConvexHull, QhullError

from unigrasp.constants import OBJECT_SEED

#: A hull thinner than this fraction of its longest side (volume / longest**3) is degenerate (flat or a line).
_MIN_HULL_VOLUME_FRAC = 1e-6
#: Vertices this close to the table (as a fraction of the longest side) form the support polygon.
_SUPPORT_EPS_FRAC = 1e-6


class ObjectDefectError(ValueError):
    """An object's mesh cannot be used (NaN vertices, empty, degenerate, unreadable); the message says why."""


@dataclass(frozen=True, eq=False)
class RestPose:
    """An object resting on the table.

    mesh : the mesh in the table frame (min z = 0, centre of mass above the origin).
    center_mass : (3,) float, in the table frame. probability : trimesh's probability of this pose (> 0).
    transform : (4, 4) float, source frame -> table frame.
    """

    mesh: trimesh.Trimesh
    center_mass: np.ndarray
    probability: float
    transform: np.ndarray


def mesh_defect(mesh: trimesh.Trimesh) -> str | None:
    """Why a mesh cannot be an object, or None if it can: empty, NaN/inf, bad indices, degenerate, inside out.

    Check the mesh as loaded (trimesh.load(..., process=False)): processing would silently drop NaN vertices.
    """
    V = np.asarray(mesh.vertices, dtype=np.float64)
    F = np.asarray(mesh.faces)
    if len(V) == 0 or len(F) == 0:
        return f"empty mesh ({len(V)} vertices, {len(F)} faces)"
    bad = int((~np.isfinite(V).all(axis=1)).sum())
    if bad:
        return f"{bad} of {len(V)} vertices are NaN or inf"
    if F.min() < 0 or F.max() >= len(V):
        return f"faces index vertices outside 0..{len(V) - 1}"
    extent = float(np.ptp(V, axis=0).max())
    if extent <= 0:
        return "degenerate: all vertices coincide"
    try:
        hull_volume = ConvexHull(V).volume
    except QhullError:
        hull_volume = 0.0
    if hull_volume < _MIN_HULL_VOLUME_FRAC * extent**3:
        return f"degenerate: flat or thin (convex hull volume {hull_volume:.3g} for longest side {extent:.3g})"
    processed = trimesh.Trimesh(V, F, process=True)
    if len(processed.faces) == 0 or processed.area <= 0:
        return "degenerate: every face has zero area"
    if processed.is_watertight and processed.volume <= 0:
        return "inside out: closed mesh with negative volume"
    return None


def center_of_mass(mesh: trimesh.Trimesh) -> np.ndarray:
    """Centre of mass (3,) for uniform density; the convex hull's for an open mesh (whose volume is undefined)."""
    if mesh.is_watertight and mesh.volume > 0:
        return np.asarray(mesh.center_mass, dtype=np.float64)
    return np.asarray(mesh.convex_hull.center_mass, dtype=np.float64)


def rest_on_table(mesh: trimesh.Trimesh, seed: int = OBJECT_SEED) -> RestPose:
    """The mesh in its most probable stable pose on the table (z = 0), centre of mass above the origin.

    mesh : a mesh without defects (see mesh_defect) in any frame and units.
    """
    com = center_of_mass(mesh)
    transforms, probs = trimesh.poses.compute_stable_poses(mesh, center_mass=com, seed=seed)
    if len(transforms) == 0:
        raise ValueError("no stable pose found (is the centre of mass outside the convex hull?)")
    T = np.array(transforms[0], dtype=np.float64)
    rested = mesh.copy()
    rested.apply_transform(T)
    c = T[:3, :3] @ com + T[:3, 3]
    shift = np.array([-c[0], -c[1], -rested.bounds[0, 2]])
    rested.apply_translation(shift)
    T[:3, 3] += shift
    return RestPose(rested, c + shift, float(probs[0]), T)


def scaled(pose: RestPose, longest_side: float) -> tuple[trimesh.Trimesh, np.ndarray, float]:
    """The rest mesh scaled about the origin so that its longest bounding-box side is longest_side (metres).

    Returns mesh, center_mass (3,) and the scale factor (relative to the rest mesh's units).
    """
    if longest_side <= 0:
        raise ValueError(f"longest_side must be > 0, got {longest_side}")
    s = longest_side / float(pose.mesh.extents.max())
    mesh = pose.mesh.copy()
    mesh.apply_scale(s)
    return mesh, pose.center_mass * s, s


def support_polygon(mesh: trimesh.Trimesh) -> np.ndarray:
    """Vertices (k, 2) of the convex support polygon: the hull of the vertices on the table, counter-clockwise.

    Returns an empty (0, 2) array when the object touches the table in fewer than 3 non-collinear points.
    """
    V = np.asarray(mesh.vertices)
    eps = _SUPPORT_EPS_FRAC * float(mesh.extents.max())
    xy = V[V[:, 2] <= V[:, 2].min() + eps, :2]
    if len(xy) < 3:
        return np.zeros((0, 2))
    try:
        hull = ConvexHull(xy)
    except QhullError:
        return np.zeros((0, 2))
    return np.asarray(xy[hull.vertices])


def is_stable(mesh: trimesh.Trimesh, center_mass: np.ndarray, margin: float = 0.0) -> bool:
    """Whether the object rests on z = 0 with its centre of mass projecting inside the support polygon.

    center_mass : (3,) float. margin : how far inside (metres) the projection must be.
    """
    if abs(float(mesh.bounds[0, 2])) > _SUPPORT_EPS_FRAC * float(mesh.extents.max()):
        return False
    poly = support_polygon(mesh)
    if len(poly) < 3:
        return False
    edges = np.roll(poly, -1, axis=0) - poly  # counter-clockwise: the inside is on the left of every edge
    rel = np.asarray(center_mass)[:2] - poly
    cross = edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0]
    return bool((cross / np.linalg.norm(edges, axis=1) > margin).all())
