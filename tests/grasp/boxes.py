"""Test objects: a box standing on the table plane z = 0, as surface points with outward normals."""

from __future__ import annotations

import numpy as np
import trimesh


def box_on_table(extents: tuple[float, float, float], n: int = 2048) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) evenly spread surface points (seeded) and their outward face normals."""
    mesh = trimesh.creation.box(extents=extents)
    mesh.apply_translation([0, 0, -mesh.bounds[0, 2]])
    pts, face = trimesh.sample.sample_surface_even(mesh, n, seed=0)
    return np.asarray(pts), mesh.face_normals[face]
