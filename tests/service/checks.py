"""Independent checks of a returned grasp: nothing here uses the service's hand model or the project's
kinematics, IK or force-closure code.

- kinematics and geometry: yourdfpy reads the URDF that was uploaded, puts the hand at the returned
  pose and joint values (its own forward kinematics, mimic joints from the file), and trimesh measures
  how far each contact point is from its finger's tip geometry;
- force closure: the antipodal condition in closed form for two contacts; for more, the contact
  wrenches (built here) and scipy's LP deciding whether the origin is strictly inside their hull;
- the support plane: every vertex of the posed collision geometry is on the plane's side.
"""

from __future__ import annotations

import io
import math
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
import yourdfpy
from scipy.optimize import linprog
from scipy.spatial.transform import Rotation

TIP_TOL_M = 0.005  # the paper's contact tolerance
PLANE_TOL_M = 0.002  # how far a link may dip below the table (the collision test's link tolerance)


def unpack(data: bytes, filename: str, folder: Path) -> Path:
    """Write an upload to a folder; the URDF's path."""
    folder.mkdir(parents=True, exist_ok=True)
    if filename.endswith(".zip"):
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            z.extractall(folder)
        return next(p for p in folder.rglob("*.urdf"))
    path = folder / filename
    path.write_bytes(data)
    return path


class Posed:
    """The uploaded URDF under yourdfpy: its forward kinematics, and each link's collision shapes built here
    from the URDF's own elements (primitives by trimesh, meshes read from the bundle)."""

    def __init__(self, urdf_path: Path) -> None:
        self.folder = urdf_path.parent
        self.urdf = yourdfpy.URDF.load(str(urdf_path), build_scene_graph=True, load_meshes=False,
                                       build_collision_scene_graph=False, load_collision_meshes=False)
        self.shapes = {name: [self._shape(c) for c in link.collisions] for name, link in self.urdf.link_map.items()}

    def _shape(self, c: Any) -> trimesh.Trimesh:
        g = c.geometry
        if g.box is not None:
            m = trimesh.creation.box(extents=g.box.size)
        elif g.cylinder is not None:
            m = trimesh.creation.cylinder(radius=g.cylinder.radius, height=g.cylinder.length, sections=64)
        elif g.sphere is not None:
            m = trimesh.creation.icosphere(subdivisions=4, radius=g.sphere.radius)
        else:
            m = trimesh.load(self.folder / g.mesh.filename, force="mesh")
            if g.mesh.scale is not None:
                m.apply_scale(g.mesh.scale)
        m.apply_transform(c.origin if c.origin is not None else np.eye(4))
        return m

    def pose(self, joint_positions: dict[str, float]) -> None:
        self.urdf.update_cfg({j: joint_positions[j] for j in self.urdf.actuated_joint_names})

    def link_meshes(self, T_world: np.ndarray, links: set[str] | None = None) -> list[trimesh.Trimesh]:
        """Collision shapes of the given links (all when None), posed, in the cloud's frame."""
        out = []
        for link, shapes in self.shapes.items():
            if links is not None and link not in links:
                continue
            T = T_world @ self.urdf.get_transform(link)
            for m in shapes:
                out.append(m.copy().apply_transform(T))
        return out


def hand_transform(pose: dict[str, list[float]]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(pose["orientation"]).as_matrix()
    T[:3, 3] = pose["position"]
    return T


def antipodal(p: np.ndarray, n: np.ndarray, mu: float) -> bool:
    """Two contacts with outward normals n: the segment lies in both friction cones."""
    half = math.atan(mu)
    d = p[1] - p[0]
    d /= np.linalg.norm(d)
    a0 = math.acos(np.clip(np.dot(-n[0], d), -1, 1))
    a1 = math.acos(np.clip(np.dot(-n[1], -d), -1, 1))
    return a0 < half and a1 < half


def lp_force_closure(p: np.ndarray, n: np.ndarray, mu: float, centroid: np.ndarray, radius: float,
                     edges: int = 16) -> bool:
    """k >= 3 point contacts with friction (pyramids of ``edges`` sides): is the origin strictly inside the
    convex hull of the primitive wrenches? Decided by scipy's LP: max s.u s.t. W u <= 0, s.u <= 1 with
    s = -sum(W) is 0 exactly when no separating direction exists (and W spans R^6)."""
    rows = []
    for pi, ni in zip(p, n, strict=True):
        a = np.cross(ni, [1.0, 0, 0] if abs(ni[0]) < 0.9 else [0, 1.0, 0])
        a /= np.linalg.norm(a)
        b = np.cross(ni, a)
        for j in range(edges):
            t = 2 * math.pi * j / edges
            f = (-ni + mu * (math.cos(t) * a + math.sin(t) * b)) / math.sqrt(1 + mu * mu)
            rows.append(np.r_[f, np.cross(pi - centroid, f) / radius])
    W = np.array(rows)
    if np.linalg.matrix_rank(W, tol=1e-9) < 6:
        return False
    s = -W.sum(0)
    res = linprog(-s, A_ub=np.vstack([W, s]), b_ub=np.r_[np.zeros(len(W)), 1.0], bounds=[(None, None)] * 6,
                  method="highs")
    return bool(res.status == 0 and -res.fun < 0.5)


def check_grasp(posed: Posed, hand: dict[str, Any], grasp: dict[str, Any], points: np.ndarray,
                normals: np.ndarray | None, plane: tuple[np.ndarray, float] | None) -> dict[str, float]:
    """Assert the grasp is what it claims; returns the measured numbers."""
    tips = {f["name"]: f["tip_link"] for f in hand["fingers"]}
    contacts = grasp["contacts"]
    assert [c["finger"] for c in contacts] == [f["name"] for f in hand["fingers"]]
    idx = np.array([c["index"] for c in contacts])
    assert len(set(idx.tolist())) == len(idx), "two fingers on one point"
    cp = np.array([c["point"] for c in contacts])
    cn = np.array([c["normal"] for c in contacts])
    assert np.allclose(cp, points[idx], atol=1e-9), "contact points are not the cloud's points at their indices"
    if normals is not None:
        assert np.allclose(cn, normals[idx], atol=1e-6)
    assert set(grasp["joint_positions"]) == {j["name"] for j in hand["joints"]}
    for j in hand["joints"]:
        v = grasp["joint_positions"][j["name"]]
        assert j["lower"] - 1e-6 <= v <= j["upper"] + 1e-6, f"{j['name']} = {v} outside its limits"
    q = np.array(grasp["hand_pose"]["orientation"])
    assert abs(np.linalg.norm(q) - 1) < 1e-6
    T = hand_transform(grasp["hand_pose"])
    posed.pose(grasp["joint_positions"])
    worst = 0.0
    for c, p in zip(contacts, cp, strict=True):
        meshes = posed.link_meshes(T, {tips[c["finger"]]})
        assert meshes, f"tip link {tips[c['finger']]} has no collision geometry in the URDF"
        d = min(float(trimesh.proximity.closest_point(m, p[None])[1][0]) for m in meshes)
        worst = max(worst, d)
    assert worst <= TIP_TOL_M, f"a fingertip is {worst * 1e3:.2f} mm from its contact (tolerance 5 mm)"
    mu = 0.5 if len(cp) == 2 else 0.65
    if len(cp) == 2:
        assert antipodal(cp, cn, mu), "the two contacts are not antipodal within the friction cones"
    else:
        centroid = points.mean(0)
        radius = float(np.linalg.norm(points - centroid, axis=1).max())
        assert lp_force_closure(cp, cn, mu, centroid, radius), "the contacts are not in force closure (LP)"
    below = 0.0
    if plane is not None:
        n, off = plane
        v = np.vstack([m.vertices for m in posed.link_meshes(T)])
        below = float(max(0.0, -(v @ n - off).min()))
        assert below <= PLANE_TOL_M, f"the hand goes {below * 1e3:.1f} mm below the support plane"
    return {"tip_mm": worst * 1e3, "below_mm": below * 1e3}
