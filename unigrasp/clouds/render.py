"""Point clouds of a mesh resting on the table (z = 0), rendered by ray casting depth from virtual cameras.

The paper renders RGB-D images from 8 viewpoints around the object, fuses them and downsamples to
L = 2048 points. Here each camera is a pinhole looking at the centre of the object's bounding box from a
ring around it (elevated, so the bottom face on the table is never seen); its pixel rays are cast
against the mesh, the first hits of all views are fused, points within TABLE_EPS_M of the table are
dropped, and farthest point sampling keeps n_points. Normals are the ground truth: the normal of the
hit triangle, turned to face the camera (outward for a closed mesh, and right even if its winding is not).

Ray casting uses Embree through ``embreex`` when it is installed (about 30x faster) and trimesh's numpy
triangle caster otherwise. Hit points are recomputed in float64 on the hit triangle's plane, since
Embree works in float32. Everything is deterministic for a given seed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import trimesh

from unigrasp.clouds.fps import farthest_point_sample
from unigrasp.constants import N_POINTS, OBJECT_SEED, TABLE_EPS_M

Backend = Literal["auto", "embree", "triangle"]

#: Rays nearer than this to grazing (|cos| of the angle to the face normal) are dropped: a sensor misses them.
_GRAZING_COS = 1e-3
#: If the views yield fewer hits than n_points, the resolution is doubled up to this many times.
_MAX_DOUBLINGS = 3


@dataclass(frozen=True, eq=False)
class RenderedCloud:
    """A rendered cloud in the table frame.

    points : (n, 3) float64 on the mesh surface. normals : (n, 3) float64 unit, outward (the hit faces').
    faces : (n,) int, the hit triangle of each point. eyes : (V, 3) float64, the camera positions.
    """

    points: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    eyes: np.ndarray


def render_cloud(
    mesh: trimesh.Trimesh,
    n_points: int = N_POINTS,
    *,
    n_views: int = 8,
    elevation_deg: float = 35.0,
    resolution: int = 64,
    fov_deg: float = 30.0,
    seed: int = OBJECT_SEED,
    backend: Backend = "auto",
) -> RenderedCloud:
    """The fused cloud of n_views cameras evenly spaced in azimuth around the object (the paper's 8 views).

    mesh : a mesh in the table frame (resting on z = 0). resolution : pixels per image side.
    The seed turns the ring by a random azimuth and picks the first FPS point.
    """
    rng = np.random.default_rng(seed)
    azimuths = rng.uniform(0.0, 2 * np.pi / n_views) + np.arange(n_views) * 2 * np.pi / n_views
    return _render(mesh, azimuths, elevation_deg, n_points, resolution, fov_deg, rng, 0.0, backend)


def single_view_cloud(
    mesh: trimesh.Trimesh,
    n_points: int = N_POINTS,
    *,
    azimuth_deg: float = 0.0,
    elevation_deg: float = 35.0,
    resolution: int = 128,
    fov_deg: float = 30.0,
    noise_std: float = 0.0,
    seed: int = OBJECT_SEED,
    backend: Backend = "auto",
) -> RenderedCloud:
    """A partial cloud seen by one camera (the real-world-like evaluation): only the camera side.

    noise_std : standard deviation (metres) of Gaussian depth noise along each ray, seeded; the normals
    stay the true ones of the hit faces.
    """
    if noise_std < 0:
        raise ValueError(f"noise_std must be >= 0, got {noise_std}")
    rng = np.random.default_rng(seed)
    azimuths = np.array([np.deg2rad(azimuth_deg)])
    return _render(mesh, azimuths, elevation_deg, n_points, resolution, fov_deg, rng, noise_std, backend)


def camera_rays(eye: np.ndarray, target: np.ndarray, resolution: int, fov_deg: float) -> np.ndarray:
    """Unit pixel ray directions of a pinhole camera at eye looking at target (world z up).

    eye, target : (3,) float. Returns directions : (resolution**2, 3) float64, row-major over pixels.
    """
    forward = target - eye
    forward = forward / np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-9:  # looking straight down or up
        right = np.array([1.0, 0.0, 0.0])
    right = right / np.linalg.norm(right)
    up = np.cross(right, forward)
    s = np.tan(np.deg2rad(fov_deg) / 2) * ((np.arange(resolution) + 0.5) / resolution * 2 - 1)
    u, v = np.meshgrid(s, -s)  # image rows from top to bottom
    d = forward + u.reshape(-1, 1) * right + v.reshape(-1, 1) * up
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def cast_rays(
    mesh: trimesh.Trimesh, origins: np.ndarray, directions: np.ndarray, backend: Backend = "auto"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """First hits of rays on the mesh.

    origins, directions : (R, 3) float (directions unit). Returns ray : (H,) int, the rays that hit;
    face : (H,) int, the triangle hit; t : (H,) float64, the distance along the ray, on the triangle's
    plane in float64. Grazing hits (|cos| < 1e-3) are dropped.
    """
    tri, ray = _intersector(mesh, backend).intersects_id(origins, directions, multiple_hits=False)
    tri = np.asarray(tri, dtype=np.int64)
    ray = np.asarray(ray, dtype=np.int64)
    n = mesh.face_normals[tri]
    v0 = mesh.triangles[tri, 0]
    cos = np.einsum("hi,hi->h", n, directions[ray])
    keep = np.abs(cos) > _GRAZING_COS
    tri, ray, n, v0, cos = tri[keep], ray[keep], n[keep], v0[keep], cos[keep]
    t = np.einsum("hi,hi->h", n, v0 - origins[ray]) / cos
    order = np.argsort(ray, kind="stable")  # Embree returns hits in no fixed order
    return ray[order], tri[order], t[order]


def has_embree() -> bool:
    """Whether the Embree ray caster (package ``embreex``) is available. (``from trimesh.ray import
    ray_pyembree`` does not say: where the import fails, ``trimesh.ray`` holds an exception wrapper under that
    name, and the service's image, which has no embreex, failed its warm-up on it.)"""
    try:
        from trimesh.ray.ray_pyembree import RayMeshIntersector  # noqa: F401
    except ImportError:
        return False
    return True


def _intersector(mesh: trimesh.Trimesh, backend: Backend) -> Any:
    if backend not in ("auto", "embree", "triangle"):
        raise ValueError(f"backend must be 'auto', 'embree' or 'triangle', got {backend!r}")
    if backend != "triangle":
        if has_embree():
            from trimesh.ray.ray_pyembree import RayMeshIntersector as Embree

            return Embree(mesh)
        if backend == "embree":
            raise ImportError("backend='embree' needs the package embreex: pip install embreex")
    from trimesh.ray.ray_triangle import RayMeshIntersector as Triangle

    return Triangle(mesh)


def _render(
    mesh: trimesh.Trimesh,
    azimuths: np.ndarray,
    elevation_deg: float,
    n_points: int,
    resolution: int,
    fov_deg: float,
    rng: np.random.Generator,
    noise_std: float,
    backend: Backend,
) -> RenderedCloud:
    _check_mesh(mesh)
    if n_points < 1:
        raise ValueError(f"n_points must be >= 1, got {n_points}")
    if resolution < 1 or not 0 < fov_deg < 180:
        raise ValueError(f"need resolution >= 1 and 0 < fov_deg < 180, got {resolution}, {fov_deg}")
    lo, hi = mesh.bounds
    target = (lo + hi) / 2
    radius = np.linalg.norm(hi - lo) / 2
    dist = 1.1 * radius / np.sin(np.deg2rad(fov_deg) / 2)  # the bounding sphere fills the image
    el = np.deg2rad(elevation_deg)
    eyes = target + dist * np.stack(
        [np.cos(el) * np.cos(azimuths), np.cos(el) * np.sin(azimuths), np.full_like(azimuths, np.sin(el))], axis=1
    )
    for _ in range(_MAX_DOUBLINGS + 1):
        dirs = np.concatenate([camera_rays(e, target, resolution, fov_deg) for e in eyes])
        origins = np.repeat(eyes, resolution**2, axis=0)
        ray, face, t = cast_rays(mesh, origins, dirs, backend)
        if noise_std > 0:
            t = t + rng.normal(0.0, noise_std, size=t.shape)
        points = origins[ray] + t[:, None] * dirs[ray]
        above = points[:, 2] >= TABLE_EPS_M
        points, face, ray = points[above], face[above], ray[above]
        if len(points) >= n_points:
            break
        resolution *= 2
    else:
        raise ValueError(f"the views saw only {len(points)} points of the mesh, fewer than n_points = {n_points}")
    normals = mesh.face_normals[face]
    facing = np.einsum("hi,hi->h", normals, dirs[ray]) > 0
    normals = np.where(facing[:, None], -normals, normals)
    idx = np.sort(farthest_point_sample(points, n_points, start=int(rng.integers(len(points)))))
    return RenderedCloud(points[idx], normals[idx], face[idx], eyes)


def _check_mesh(mesh: trimesh.Trimesh) -> None:
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError("mesh must be a trimesh.Trimesh with at least one face")
    if not np.isfinite(mesh.vertices).all():
        raise ValueError("mesh vertices must be finite (no NaN or inf)")
