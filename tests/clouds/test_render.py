"""Rendered clouds: on the surface, above the table, face normals, only what the cameras see."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from tests.hiding import hide_imports
from unigrasp.clouds.render import camera_rays, cast_rays, has_embree, render_cloud, single_view_cloud
from unigrasp.constants import N_POINTS, TABLE_EPS_M


def _box() -> trimesh.Trimesh:
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    box.apply_translation([0, 0, 0.5])
    return box


def _sphere() -> trimesh.Trimesh:
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    sphere.apply_translation([0, 0, 0.5])
    return sphere


def _box_face_normal(p: np.ndarray) -> np.ndarray:
    """The outward normal of the unit box face (centre (0, 0, 0.5)) each point lies on."""
    q = p - [0, 0, 0.5]
    axis = np.argmax(np.abs(q), axis=1)
    n = np.zeros_like(q)
    n[np.arange(len(q)), axis] = np.sign(q[np.arange(len(q)), axis])
    return n


def test_box_cloud_on_surface_above_table_with_face_normals() -> None:
    cloud = render_cloud(_box())
    P, N = cloud.points, cloud.normals
    assert P.shape == (N_POINTS, 3) and N.shape == (N_POINTS, 3) and cloud.eyes.shape == (8, 3)
    q = np.abs(P - [0, 0, 0.5])
    assert np.all(np.abs(q.max(axis=1) - 0.5) < 1e-6)  # on the surface of the box
    assert P[:, 2].min() >= TABLE_EPS_M  # the bottom face is on the table, unseen
    np.testing.assert_allclose(N, _box_face_normal(P), atol=1e-9)
    # Every visible face (4 sides and the top) is seen.
    seen = {tuple(v) for v in _box_face_normal(P).astype(int)}
    assert seen == {(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1)}
    assert len(np.unique(P, axis=0)) == N_POINTS


def test_sphere_cloud_on_surface_with_outward_face_normals() -> None:
    mesh = _sphere()
    cloud = render_cloud(mesh)
    _, dist, _ = trimesh.proximity.closest_point(mesh, cloud.points)
    assert dist.max() < 1e-6
    np.testing.assert_allclose(cloud.normals, mesh.face_normals[cloud.faces], atol=1e-12)
    radial = cloud.points - [0, 0, 0.5]
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    assert np.einsum("ij,ij->i", cloud.normals, radial).min() > 0.95
    assert cloud.points[:, 2].min() >= TABLE_EPS_M
    # Seen from 35 degrees up, the lower cap under the tangent cone stays hidden; the rest is covered.
    assert cloud.points[:, 2].max() > 0.99 and cloud.points[:, 2].min() < 0.3


def test_deterministic_and_seeded() -> None:
    a, b, c = render_cloud(_box(), seed=3), render_cloud(_box(), seed=3), render_cloud(_box(), seed=4)
    np.testing.assert_array_equal(a.points, b.points)
    assert not np.array_equal(a.points, c.points)


def test_single_view_sees_only_the_camera_side() -> None:
    cloud = single_view_cloud(_sphere(), azimuth_deg=0.0)
    eye = cloud.eyes[0]
    assert cloud.points.shape == (N_POINTS, 3) and eye[0] > 0 and abs(eye[1]) < 1e-9
    towards = np.einsum("ij,ij->i", cloud.normals, eye - cloud.points)
    assert towards.min() > 0  # every point faces the camera
    assert cloud.points[:, 0].min() > -0.5 * np.sin(np.deg2rad(35.0)) - 1e-3  # the far side is hidden
    box = single_view_cloud(_box(), azimuth_deg=45.0)
    faces = {tuple(v) for v in _box_face_normal(box.points).astype(int)}
    assert faces == {(1, 0, 0), (0, 1, 0), (0, 0, 1)}


def test_single_view_noise_is_along_the_rays() -> None:
    clean = single_view_cloud(_box(), seed=0)
    noisy = single_view_cloud(_box(), noise_std=0.002, seed=0)
    q = np.abs(noisy.points - [0, 0, 0.5])
    off = np.abs(q.max(axis=1) - 0.5)
    assert 0.0005 < np.median(off) < 0.003 and np.abs(clean.points - [0, 0, 0.5]).max() <= 0.5 + 1e-6
    with pytest.raises(ValueError, match="noise_std"):
        single_view_cloud(_box(), noise_std=-1.0)


def test_camera_rays_cover_the_field_of_view() -> None:
    d = camera_rays(np.array([3.0, 0, 0]), np.zeros(3), 16, 30.0)
    assert d.shape == (256, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    angle = np.degrees(np.arccos(-d[:, 0]))
    assert angle.max() < 15 * np.sqrt(2) and angle.max() > 14


@pytest.mark.skipif(not has_embree(), reason="embreex is not installed")
def test_embree_and_triangle_casters_agree() -> None:
    mesh = _sphere()
    eye = np.array([2.0, 0.5, 1.5])
    dirs = camera_rays(eye, np.array([0, 0, 0.5]), 24, 40.0)
    origins = np.repeat(eye[None], len(dirs), axis=0)
    ray_e, _, t_e = cast_rays(mesh, origins, dirs, backend="embree")
    ray_t, _, t_t = cast_rays(mesh, origins, dirs, backend="triangle")
    common, ie, it = np.intersect1d(ray_e, ray_t, return_indices=True)
    assert len(common) >= 0.99 * max(len(ray_e), len(ray_t))  # rays on an edge may fall either way
    np.testing.assert_allclose(t_e[ie], t_t[it], atol=1e-9)


HIDE_EMBREE = hide_imports("embreex") + """
import json
from unigrasp.clouds.render import has_embree
from unigrasp.inference.predictor import warm_up
warm_up()  # a hand prepared (its pads' distal points cast rays) and one grasp planned, as the service starts
print(json.dumps({"has_embree": has_embree()}))
"""


def test_without_embreex_the_triangle_caster_serves() -> None:
    """embreex is in the data extra, not the service's install (the image has none): without it the rays go
    to trimesh's own caster, and a hand is prepared and planned for as at the service's start."""
    import json
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", HIDE_EMBREE], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    assert json.loads(out.stdout.strip().splitlines()[-1]) == {"has_embree": False}


def test_bad_inputs() -> None:
    with pytest.raises(ValueError, match="at least one face"):
        render_cloud(trimesh.Trimesh())
    with pytest.raises(ValueError, match="backend"):
        render_cloud(_box(), backend="optix")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="fewer than n_points"):
        render_cloud(_box(), n_points=10**7, resolution=8)
