"""The 1000 objects of pybullet's ``random_urdfs`` (the paper's "1000 objects available in Bullet").

Read at run time from the installed ``pybullet_data`` package (never copied into the repository):
``random_urdfs/NNN/NNN.urdf`` names a mesh and a scale; the visual and the collision geometry are the
same OBJ, a union of convex pieces. Object ids are ``bullet_000`` .. ``bullet_999``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
from defusedxml import ElementTree

from unigrasp.clouds.objects.pose import ObjectDefectError

#: Number of objects in random_urdfs, and the prefix of their object ids.
N_BULLET_OBJECTS = 1000
PREFIX = "bullet_"


def bullet_ids() -> list[str]:
    """Every random_urdfs object id, bullet_000 .. bullet_999 (broken ones included: see mesh_defect)."""
    return [f"{PREFIX}{i:03d}" for i in range(N_BULLET_OBJECTS)]


def bullet_index(object_id: str) -> int:
    """The number of a random_urdfs object id: 'bullet_042' -> 42."""
    digits = object_id[len(PREFIX) :]
    if not object_id.startswith(PREFIX) or len(digits) != 3 or not digits.isdigit():
        raise ValueError(f"random_urdfs object ids are bullet_000 .. bullet_999, got {object_id!r}")
    i = int(digits)
    return i


def random_urdfs_dir() -> Path:
    """The installed random_urdfs folder (needs the package pybullet, extra 'data')."""
    try:
        import pybullet_data
    except ImportError as e:
        raise ImportError("the random_urdfs objects need pybullet: pip install 'unigrasp[data]'") from e
    return Path(pybullet_data.getDataPath()) / "random_urdfs"


def urdf_mesh(object_id: str) -> tuple[Path, np.ndarray]:
    """The collision mesh file of an object and its URDF scale (3,), read from the URDF."""
    i = bullet_index(object_id)
    urdf = random_urdfs_dir() / f"{i:03d}" / f"{i:03d}.urdf"
    if not urdf.is_file():
        raise FileNotFoundError(f"{urdf} is missing: is pybullet_data installed completely?")
    root = ElementTree.parse(urdf).getroot()
    node = root.find(".//collision/geometry/mesh")
    if node is None:
        node = root.find(".//visual/geometry/mesh")
    if node is None or not node.get("filename"):
        raise ObjectDefectError(f"{urdf.name} names no mesh file")
    path = urdf.parent / str(node.get("filename"))
    scale = np.array([float(v) for v in (node.get("scale") or "1 1 1").split()], dtype=np.float64)
    if scale.shape != (3,) or not np.isfinite(scale).all() or (scale <= 0).any():
        raise ObjectDefectError(f"{urdf.name} has a bad mesh scale {node.get('scale')!r}")
    return path, scale


def load_bullet_mesh(object_id: str) -> trimesh.Trimesh:
    """An object's mesh, unprocessed (so that defects show), with the URDF scale applied (metres).

    Returns the mesh as trimesh reads the OBJ with process=False; check it with pose.mesh_defect.
    """
    path, scale = urdf_mesh(object_id)
    try:
        loaded = trimesh.load(path, force="mesh", process=False)
    except Exception as e:  # trimesh raises many types on a bad file
        raise ObjectDefectError(f"{path.name} cannot be read: {e}") from e
    if not isinstance(loaded, trimesh.Trimesh):
        raise ObjectDefectError(f"{path.name} holds no triangle mesh")
    vertices = np.asarray(loaded.vertices, dtype=np.float64) * scale
    return trimesh.Trimesh(vertices, np.asarray(loaded.faces), process=False)
