"""Seeded procedural objects: boxes, cylinders, spheres, capsules, superquadrics and random convex hulls.

Each id names its shape completely: ``proc_<kind>_<index>`` (e.g. ``proc_box_0007``) is built from a
generator seeded by (OBJECT_SEED, kind, index), so the same id is the same shape on every machine.
Shapes are made at about unit size with random proportions; the 5 instance scales come later (pose.py),
as for the Bullet objects. "Spheres" are mildly ellipsoidal (axes 0.7 to 1), so that they differ.
Superquadrics have exponents in [0.25, 1.5]: convex, from box-like to pinched octahedra.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import trimesh

from unigrasp.constants import OBJECT_SEED

KINDS = ("box", "cylinder", "sphere", "capsule", "superquadric", "hull")

#: Procedural objects per kind (ids proc_<kind>_0000 .. proc_<kind>_0039).
PER_KIND = 40

PREFIX = "proc_"


def procedural_ids(per_kind: int = PER_KIND) -> list[str]:
    """Every procedural object id, kind by kind."""
    return [f"{PREFIX}{kind}_{i:04d}" for kind in KINDS for i in range(per_kind)]


def parse_procedural_id(object_id: str) -> tuple[str, int]:
    """'proc_box_0007' -> ('box', 7); a clear ValueError for anything else."""
    parts = object_id.split("_")
    if len(parts) != 3 or parts[0] + "_" != PREFIX or parts[1] not in KINDS or not parts[2].isdigit():
        raise ValueError(f"not a procedural object id (proc_<kind>_<index>, kind in {KINDS}): {object_id!r}")
    return parts[1], int(parts[2])


def make_procedural(object_id: str) -> trimesh.Trimesh:
    """The closed, outward-wound mesh of a procedural object id (about unit size, centred at the origin)."""
    kind, index = parse_procedural_id(object_id)
    rng = np.random.default_rng([OBJECT_SEED, KINDS.index(kind), index])
    mesh = _BUILDERS[kind](rng)
    # A random orientation, so that the rest pose (not the construction axes) decides how it lies.
    mesh.apply_transform(trimesh.transformations.random_rotation_matrix(rng.random(3)))
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    return mesh


def superquadric(axes: np.ndarray, e1: float, e2: float, subdivisions: int = 4) -> trimesh.Trimesh:
    """A superellipsoid with semi-axes (3,) and exponents e1 (latitude), e2 (longitude).

    Vertices are the icosphere's, mapped by the superquadric parametrisation, so the mesh stays closed.
    """
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions)
    u = sphere.vertices / np.linalg.norm(sphere.vertices, axis=1, keepdims=True)
    eta = np.arcsin(np.clip(u[:, 2], -1, 1))
    omega = np.arctan2(u[:, 1], u[:, 0])

    def spow(x: np.ndarray, e: float) -> np.ndarray:
        return np.sign(x) * np.abs(x) ** e

    ce = spow(np.cos(eta), e1)
    v = np.stack([ce * spow(np.cos(omega), e2), ce * spow(np.sin(omega), e2), spow(np.sin(eta), e1)], axis=1)
    return trimesh.Trimesh(v * axes, sphere.faces, process=True)


def _box(rng: np.random.Generator) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=rng.uniform(0.3, 1.0, 3))


def _cylinder(rng: np.random.Generator) -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=rng.uniform(0.15, 0.5), height=rng.uniform(0.3, 1.0), sections=48)


def _sphere(rng: np.random.Generator) -> trimesh.Trimesh:
    mesh = trimesh.creation.icosphere(subdivisions=3)
    mesh.apply_transform(np.diag([*rng.uniform(0.7, 1.0, 3), 1.0]))
    return mesh


def _capsule(rng: np.random.Generator) -> trimesh.Trimesh:
    return trimesh.creation.capsule(height=rng.uniform(0.2, 1.0), radius=rng.uniform(0.1, 0.4), count=[24, 24])


def _superquadric(rng: np.random.Generator) -> trimesh.Trimesh:
    return superquadric(rng.uniform(0.4, 1.0, 3), float(rng.uniform(0.25, 1.5)), float(rng.uniform(0.25, 1.5)))


def _hull(rng: np.random.Generator) -> trimesh.Trimesh:
    pts = rng.normal(size=(int(rng.integers(10, 40)), 3)) * rng.uniform(0.3, 1.0, 3)
    return trimesh.convex.convex_hull(pts)


_BUILDERS: dict[str, Callable[[np.random.Generator], trimesh.Trimesh]] = {
    "box": _box,
    "cylinder": _cylinder,
    "sphere": _sphere,
    "capsule": _capsule,
    "superquadric": _superquadric,
    "hull": _hull,
}
