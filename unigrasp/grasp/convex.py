"""Convex pieces of a link mesh for collision: the exact hull, a conservative decomposition where one hull
is too coarse.

Every piece CONTAINS its part of the mesh, so a point inside the mesh is inside some piece (the test
misses nothing); pieces are larger than the mesh only where a hull bridges a concavity, by about
CONCAVITY_M where the decomposition had the depth to get there.

1. **One shape per link.** A link's mesh is the concatenation of its geometries (a capsule and a pad
   box, say) and is treated as one: pieces made per connected component would each be shallower than
   their union where they touch, and miss points deep in the seam.
2. **Exact hulls, bounded.** Up to MAX_HULL_POINTS vertices, the exact hull of all of them (qhull).
   Past that the planes come from the hull of a seeded random subset and are each pushed out to the
   farthest vertex along their normal: a plain subsample would put the hull inside the mesh; pushed
   planes hold every vertex, so the piece still contains the mesh (conservative), at O(n) per plane.
   Past MAX_FACETS planes, a farthest-point spread of them (over their normals) is kept with the six
   bounding-box planes: each a supporting plane, so again conservative. :attr:`ConvexPiece.excess`
   bounds how much larger a piece is than the exact hull (its corners' distance to hull samples).
3. **Decomposition.** A mesh whose hull reaches more than CONCAVITY_M away from its surface (a curled
   finger, a palm with a cavity, separate shells) is cut in two by a plane (a PCA axis at the median,
   the one whose halves have the smallest hull volumes), recursively up to MAX_DEPTH. A half is the set
   of triangles clipped to its side of the plane moved ``overlap`` across the cut: its vertices, with the
   points where edges cross that plane, span a hull that contains the solid's part on that side (a
   cross-section lies in the hull of its boundary points), and with the region's corners where three
   cut planes meet inside the parent's hull (a corner inside the solid is on no triangle). The
   overlap, at least the largest collision tolerance, makes a point deeper than a tolerance inside the
   mesh that deep inside one piece: its ball lies within one piece's widened side of every cut.
   Distances to the surface, for the cut decisions only, use SURFACE_SAMPLES area-weighted surface
   samples in a k-d tree (no r-tree of the triangles); containment never depends on them.

Cost per link: hulls of at most MAX_HULL_POINTS points, O(n) plane pushes, and per cut (at most
2^MAX_DEPTH - 1) three hulls of SPLIT_VERTICES vertices and two linear passes over the triangles: linear
in the mesh size (plus the n log n of the subset and k-d tree builds).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError, cKDTree

from unigrasp.clouds.fps import farthest_point_sample
from unigrasp.constants import CONTACT_TOL_M

#: Facet planes kept per convex piece (the three catalog palms have more; see module docstring).
MAX_FACETS = 512
#: Points a hull is computed on; past that, a random subset's planes pushed out to all points.
MAX_HULL_POINTS = 4096
#: A shape is decomposed when its hull reaches further than this from its surface.
CONCAVITY_M = 0.002
#: Cut depth of the decomposition: at most 2^MAX_DEPTH pieces per shape.
MAX_DEPTH = 3
#: A closed shape is taken as convex when its volume fills its hull but for a mean gap under this.
CONVEX_GAP_M = 1e-4
#: Surface samples (area weighted) and hull-surface samples behind the concavity estimate.
SURFACE_SAMPLES = 8000
HULL_SAMPLES = 512
#: Vertices (a seeded subset) on which the cut planes are compared.
SPLIT_VERTICES = 500
#: Thickness given to flat pieces (a zero-thickness pad) so that they are solids.
FLAT_THICKNESS_M = 1e-4


@dataclass
class ConvexPiece:
    """A convex solid: planes (F, 4) rows [n, b], unit n, ``n . p <= b`` inside; vertices (V, 3) of the
    exact hull; excess: how far at most the planes' polytope reaches outside the exact hull (0: exact)."""

    planes: np.ndarray
    vertices: np.ndarray
    excess: float = 0.0


def _qhull(points: np.ndarray) -> ConvexHull:
    v = np.asarray(points, dtype=float)
    try:
        return ConvexHull(v)
    except (QhullError, ValueError):  # flat (or smaller): thicken along the thinnest direction
        v = np.unique(v, axis=0)
        c = v.mean(0)
        axis = np.linalg.svd(v - c, full_matrices=True)[2][-1] if len(v) > 1 else np.array([0.0, 0.0, 1.0])
        fat = np.vstack([v + FLAT_THICKNESS_M * axis, v - FLAT_THICKNESS_M * axis])
        if len(v) < 3:  # a point or a segment: a small box around it
            fat = np.vstack([fat + FLAT_THICKNESS_M * e for e in np.vstack([np.eye(3), -np.eye(3)])])
        return ConvexHull(fat)


def _bounded(points: np.ndarray) -> np.ndarray:
    """At most MAX_HULL_POINTS of the points (a seeded random subset), for the hull's SHAPE only."""
    if len(points) <= MAX_HULL_POINTS:
        return points
    return points[np.sort(np.random.default_rng(0).choice(len(points), MAX_HULL_POINTS, replace=False))]


def hull_piece(points: np.ndarray, h: ConvexHull | None = None) -> ConvexPiece:
    """A convex piece containing the points (n, 3): their exact hull, at most MAX_FACETS + 6 planes (``h``:
    the qhull of ``_bounded(points)``, if the caller has it).

    Past MAX_HULL_POINTS points the planes come from the hull of a random subset, each then
    pushed out to the farthest of ALL the points along its normal: still every point on the inside
    (conservative), at O(n) per plane. Past MAX_FACETS planes, a farthest-point spread of them is kept
    (each a supporting plane, so their intersection still holds the points) with the six bounding-box
    planes. ``excess`` bounds how far the piece reaches outside the exact hull: the distance of its
    corners from the nearest of samples of the hull's surface."""
    pts = np.asarray(points, dtype=float)
    sub = _bounded(pts)
    h = h or _qhull(sub)
    eq = np.unique(np.round(h.equations, 12), axis=0)  # coplanar triangles share a plane
    planes = np.hstack([eq[:, :3], -eq[:, 3:]])  # n . p + d <= 0  ->  n . p <= -d
    if len(planes) > MAX_FACETS:
        planes = planes[np.sort(farthest_point_sample(planes[:, :3], MAX_FACETS))]
    exact = len(sub) == len(pts) and len(planes) == len(eq)
    if exact:
        return ConvexPiece(planes, h.points[h.vertices])
    if len(sub) < len(pts):
        planes[:, 3] = (pts @ planes[:, :3].T).max(axis=0)  # supporting planes of all the points
    lo, hi = pts.min(0), pts.max(0)
    box = np.vstack([np.hstack([np.eye(3), hi[:, None]]), np.hstack([-np.eye(3), -lo[:, None]])])
    planes = np.vstack([planes, box])
    try:  # the piece's corners: its vertices (the table test) and its excess
        corners = HalfspaceIntersection(np.hstack([planes[:, :3], -planes[:, 3:]]), sub.mean(0)).intersections
    except (QhullError, ValueError):
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    # Upper bound of the excess: each corner's distance to the nearest of points spread over the (subset's)
    # hull surface, all of which lie in the exact hull.
    surf, _ = trimesh.sample.sample_surface(trimesh.Trimesh(h.points, h.simplices, process=False), HULL_SAMPLES * 8,
                                            seed=0)
    d, _ = cKDTree(np.vstack([np.asarray(surf), h.points[h.vertices]])).query(corners)
    return ConvexPiece(planes, corners, float(np.max(d)))


class _Surface:
    """Area-weighted samples of a shape's surface in a k-d tree; ``distance`` is an estimate within
    ``spacing`` (the mean sample spacing) above the true distance to the surface."""

    def __init__(self, mesh: trimesh.Trimesh) -> None:
        pts, _ = trimesh.sample.sample_surface(mesh, SURFACE_SAMPLES, seed=0)
        self.tree = cKDTree(np.vstack([np.asarray(pts), mesh.vertices]))
        self.spacing = float(np.sqrt(max(mesh.area, 1e-12) / SURFACE_SAMPLES))

    def distance(self, points: np.ndarray) -> np.ndarray:
        d, _ = self.tree.query(points)
        return np.maximum(np.asarray(d) - self.spacing, 0.0)


def _concavity(h: ConvexHull, surface: _Surface, cuts: list[tuple[np.ndarray, float]]) -> float:
    """How far a piece's hull ``h`` reaches from the shape's surface: samples of the hull's surface that do
    not lie on one of the piece's cut planes (those are inside the solid), their distance to the surface."""
    hm = trimesh.Trimesh(h.points, h.simplices, process=False)
    q, _ = trimesh.sample.sample_surface(hm, HULL_SAMPLES, seed=0)
    q = np.asarray(q)
    on_cut = np.zeros(len(q), dtype=bool)
    for n, o in cuts:
        on_cut |= np.abs(q @ n - o) < 1e-7
    q = q[~on_cut]
    return float(surface.distance(q).max()) if len(q) else 0.0


def _split(v: np.ndarray, f: np.ndarray, overlap: float) -> tuple[np.ndarray, float] | None:
    """The cut plane (unit normal, offset) through the median along the PCA axis whose two halves' vertex
    hulls have the smallest total volume; None when no axis splits the vertices."""
    used = v[np.unique(f)]
    if len(used) > SPLIT_VERTICES:  # the choice only: a seeded subset is enough to compare the axes
        used = used[np.random.default_rng(0).choice(len(used), SPLIT_VERTICES, replace=False)]
    c = used.mean(0)
    axes = np.linalg.svd(used - c, full_matrices=False)[2]
    best: tuple[float, np.ndarray, float] | None = None
    for n in axes:
        s = used @ n
        o = float(np.median(s))
        lo, hi = used[s <= o + overlap], used[s >= o - overlap]
        if len(lo) < 4 or len(hi) < 4 or min(o - s.min(), s.max() - o) < 2 * overlap:
            continue  # too thin along n for two overlapping halves to be smaller than the whole
        try:
            vol = ConvexHull(lo).volume + ConvexHull(hi).volume
        except (QhullError, ValueError):
            continue
        if best is None or vol < best[0]:
            best = (vol, n, o)
    return None if best is None else (best[1], best[2])


def _corners(cuts: list[tuple[np.ndarray, float]], parent: ConvexHull) -> np.ndarray:
    """(c, 3) corners of the region {n . p >= e for (n, e) in cuts} (where three cut planes meet) that lie
    in the parent's hull: the solid's part in the region may reach them away from any triangle."""
    out = []
    for i in range(len(cuts)):
        for j in range(i + 1, len(cuts)):
            for k in range(j + 1, len(cuts)):
                A = np.stack([cuts[i][0], cuts[j][0], cuts[k][0]])
                if abs(np.linalg.det(A)) < 1e-9:
                    continue
                p = np.linalg.solve(A, np.array([cuts[i][1], cuts[j][1], cuts[k][1]]))
                in_hull = np.all(parent.equations[:, :3] @ p + parent.equations[:, 3] <= 1e-9)
                if in_hull and all(n @ p >= e - 1e-9 for n, e in cuts):
                    out.append(p)
    return np.array(out).reshape(-1, 3)


def _decompose(v: np.ndarray, f: np.ndarray, surface: _Surface, overlap: float, cuts: list[tuple[np.ndarray, float]],
               depth: int, out: list[ConvexPiece], h: ConvexHull | None = None,
               parent: ConvexHull | None = None) -> None:
    """Pieces of the triangles (v, f), already clipped to the region {n . p >= e for (n, e) in cuts}."""
    pts = v[np.unique(f)]
    if parent is not None and len(cuts) >= 3:
        pts = np.vstack([pts, _corners(cuts, parent)])
    h = h or _qhull(_bounded(pts))  # for the cut decision (exact below MAX_HULL_POINTS)
    plane = None if depth >= MAX_DEPTH or _concavity(h, surface, cuts) <= CONCAVITY_M else _split(v, f, overlap)
    if plane is None:
        out.append(hull_piece(pts, h))
        return
    n, o = plane
    for sign in (1.0, -1.0):
        # The halves overlap by ``overlap`` on each side of the cut: n . p >= o - overlap and
        # n . p <= o + overlap (slice_faces_plane keeps n . p >= n . origin, triangles clipped exactly).
        edge = o - sign * overlap
        sv, sf = trimesh.intersections.slice_faces_plane(v, f, sign * n, edge * n)[:2]
        if sf is None or not len(sf):
            continue
        _decompose(np.asarray(sv), np.asarray(sf), surface, overlap, [*cuts, (sign * n, sign * edge)], depth + 1,
                   out, parent=h)


def _convex_enough(mesh: trimesh.Trimesh, h: ConvexHull) -> bool:
    """A closed, connected mesh whose volume fills its hull ``h`` but for a mean gap under CONVEX_GAP_M:
    one hull, no sampling needed (volumes of several overlapping shells would not tell)."""
    if len(mesh.faces) < 8:
        return True
    return bool(mesh.is_watertight and mesh.body_count == 1
                and h.volume - abs(float(mesh.volume)) <= CONVEX_GAP_M * h.area)


def convex_pieces(mesh: trimesh.Trimesh, overlap: float = CONTACT_TOL_M) -> list[ConvexPiece]:
    """Convex pieces whose union contains ``mesh`` (vertices (n, 3), in its own frame); see the module.
    overlap : how far the halves of a cut reach across it (metres), at least the largest penetration
    tolerance the pieces are tested with."""
    out: list[ConvexPiece] = []
    h = _qhull(_bounded(np.asarray(mesh.vertices)))
    if _convex_enough(mesh, h):
        return [hull_piece(mesh.vertices, h)]
    _decompose(np.asarray(mesh.vertices), np.asarray(mesh.faces), _Surface(mesh), overlap, [], 0, out, h)
    return out
