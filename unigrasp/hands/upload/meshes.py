"""Loading hand meshes (STL, OBJ, DAE, PLY) with vertex and face caps, cached.

Face counts are checked from the file itself before trimesh parses it where that is cheap (the binary
STL header, ASCII STL facets, the PLY header, OBJ face lines), and on the loaded mesh always. Meshes are
read with a resolver that resolves nothing, so an OBJ ``mtllib`` or a COLLADA texture cannot make
trimesh open a file outside the bundle; COLLADA text passes the DTD/entity scan first (pycollada parses
with ``huge_tree=True``). The same mesh is used by many hands, so loads are cached by
``(path, mtime, size, scale, limits)``; callers get a copy they may transform.
"""

from __future__ import annotations

import functools
import io
import re
import struct
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from unigrasp.errors import HandFormatError, MeshLimitError, UnsafeBundleError, UnsupportedFormatError
from unigrasp.hands.upload.limits import BundleLimits
from unigrasp.hands.upload.xml_safety import refuse_dtd

#: Mesh file suffixes we read -> trimesh file type.
MESH_TYPES = {".stl": "stl", ".obj": "obj", ".dae": "dae", ".ply": "ply"}
#: Meshes kept in the cache.
CACHE_SIZE = 64

_PLY_ELEMENT_RE = re.compile(rb"^element\s+(\w+)\s+(\d+)", re.MULTILINE)
_OBJ_FACE_RE = re.compile(rb"^[ \t]*f[ \t]", re.MULTILINE)
_OBJ_VERTEX_RE = re.compile(rb"^[ \t]*v[ \t]", re.MULTILINE)
_ENDFACET_RE = re.compile(rb"endfacet", re.IGNORECASE)


class _NoResolver(trimesh.resolvers.Resolver):
    """A resolver that finds nothing: materials and textures referenced by a mesh are never opened."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        pass

    def get(self, key: str) -> bytes:
        raise FileNotFoundError(f"mesh assets are not loaded: {key}")

    def write(self, name: str, data: Any) -> None:
        raise PermissionError("mesh assets are read-only")

    def namespaced(self, namespace: str) -> _NoResolver:
        return self

    def keys(self) -> list[str]:
        return []


def _stl_face_count(data: bytes, name: str) -> int:
    """Faces an STL holds or claims: the binary header's count, or the ASCII file's facets."""
    n = struct.unpack_from("<I", data, 80)[0] if len(data) >= 84 else -1
    if n >= 0 and len(data) == 84 + 50 * n:
        return int(n)
    if data[:1024].lstrip().lower().startswith(b"solid") and b"facet" in data[:4096].lower():
        return len(_ENDFACET_RE.findall(data))
    if n < 0:
        raise MeshLimitError(f"Mesh {name}: {len(data)} bytes is too short to be an STL file.")
    return int(n)  # a binary STL whose size does not match: trust the claim only for the cap


def _precount(data: bytes, file_type: str, name: str) -> tuple[int, int]:
    """``(faces, vertices)`` read cheaply from the file before parsing; -1 where unknown."""
    if file_type == "stl":
        return _stl_face_count(data, name), -1
    if file_type == "ply":
        end = data.find(b"end_header", 0, 1 << 16)
        counts = dict(_PLY_ELEMENT_RE.findall(data[: end if end >= 0 else 1 << 16]))
        return int(counts.get(b"face", -1)), int(counts.get(b"vertex", -1))
    if file_type == "obj":
        return len(_OBJ_FACE_RE.findall(data)), len(_OBJ_VERTEX_RE.findall(data))
    return -1, -1


def _check_counts(name: str, faces: int, vertices: int, max_faces: int, max_vertices: int) -> None:
    if faces > max_faces:
        raise MeshLimitError(
            f"Mesh {name} has {faces} faces, more than the limit of {max_faces}; simplify it (decimate)."
        )
    if vertices > max_vertices:
        raise MeshLimitError(
            f"Mesh {name} has {vertices} vertices, more than the limit of {max_vertices}; simplify it."
        )


def check_mesh_bytes(name: str, data: bytes, limits: BundleLimits) -> None:
    """Refuse a mesh file over the face/vertex caps from its header alone, before any parser reads it
    (used where another library -- MuJoCo -- parses the file). Unknown types pass."""
    file_type = MESH_TYPES.get(Path(name).suffix.lower())
    if file_type is None:
        return
    faces, vertices = _precount(data, file_type, name)
    _check_counts(name, faces, vertices, limits.max_mesh_faces, limits.max_mesh_vertices)


def _as_scale(scale: float | Sequence[float]) -> tuple[float, float, float]:
    s = np.broadcast_to(np.asarray(scale, dtype=float), (3,))
    if not np.isfinite(s).all() or (s == 0).any():
        raise HandFormatError(f"Mesh scale {scale!r} must be three finite, non-zero numbers.")
    return (float(s[0]), float(s[1]), float(s[2]))


def load_mesh(
    path: Path, limits: BundleLimits, scale: float | Sequence[float] = (1.0, 1.0, 1.0)
) -> trimesh.Trimesh:
    """Load one mesh file as a single triangle mesh in the file's units, scaled per axis by ``scale``.

    Scenes (DAE, multi-object OBJ) are flattened: each part moved by its scene transform, then
    concatenated. Returns a fresh :class:`trimesh.Trimesh` (vertices ``(n, 3) float``, faces
    ``(m, 3) int``) the caller may modify.

    Raises :class:`UnsupportedFormatError` for other file types, :class:`MeshLimitError` when the mesh
    has more than ``limits.max_mesh_faces`` faces or ``limits.max_mesh_vertices`` vertices, or is
    unreadable, empty or not finite, :class:`HandFormatError` when the file is missing.
    """
    path = Path(path)
    file_type = MESH_TYPES.get(path.suffix.lower())
    if file_type is None:
        raise UnsupportedFormatError(
            f"Mesh {path.name}: {path.suffix or 'a file without a suffix'} is not read; "
            "use STL, OBJ, DAE or PLY."
        )
    try:
        st = path.stat()
    except OSError:
        raise HandFormatError(f"Mesh file {path.name} does not exist.") from None
    mesh = _load_cached(
        str(path.resolve()),
        st.st_mtime_ns,
        st.st_size,
        _as_scale(scale),
        limits.max_mesh_faces,
        limits.max_mesh_vertices,
    )
    return mesh.copy()


@functools.lru_cache(maxsize=CACHE_SIZE)
def _load_cached(
    path: str,
    mtime_ns: int,
    size: int,
    scale: tuple[float, float, float],
    max_faces: int,
    max_vertices: int,
) -> trimesh.Trimesh:
    """The cached load behind :func:`load_mesh` (mtime and size in the key invalidate edited files)."""
    p = Path(path)
    name = p.name
    file_type = MESH_TYPES[p.suffix.lower()]
    try:
        data = p.read_bytes()
    except OSError as e:
        raise MeshLimitError(f"Mesh {name} cannot be read: {e.strerror}.") from None
    if not data:
        raise MeshLimitError(f"Mesh {name} is an empty file.")
    faces, vertices = _precount(data, file_type, name)
    _check_counts(name, faces, vertices, max_faces, max_vertices)
    if file_type == "dae":
        refuse_dtd(data, what=f"mesh {name}")
    try:
        scene = trimesh.load_scene(
            io.BytesIO(data), file_type=file_type, resolver=_NoResolver(), skip_materials=True
        )
        parts = [g for g in scene.dump(concatenate=False) if isinstance(g, trimesh.Trimesh) and len(g.faces)]
    except (MeshLimitError, UnsafeBundleError):
        raise
    except Exception as e:  # trimesh and its readers raise many types on bad files
        raise MeshLimitError(f"Mesh {name} cannot be read as {file_type.upper()}: {e}") from None
    if not parts:
        raise MeshLimitError(f"Mesh {name} holds no triangles.")
    mesh = parts[0] if len(parts) == 1 else trimesh.util.concatenate(parts)
    if not isinstance(mesh, trimesh.Trimesh):
        raise MeshLimitError(f"Mesh {name} holds no triangles.")
    if scale != (1.0, 1.0, 1.0):
        mesh.apply_transform(np.diag([*scale, 1.0]))
    if not np.isfinite(mesh.vertices).all():
        raise MeshLimitError(f"Mesh {name} has NaN or infinite vertex coordinates.")
    _check_counts(name, len(mesh.faces), len(mesh.vertices), max_faces, max_vertices)
    return mesh


def simplify(mesh: trimesh.Trimesh, max_faces: int) -> trimesh.Trimesh:
    """A copy of ``mesh`` with at most about ``max_faces`` faces (quadric decimation), or ``mesh`` itself
    when it has no more. Used where an analysis must not grow with the raw mesh (pads, issue 8)."""
    if len(mesh.faces) <= max_faces:
        return mesh
    try:
        out = mesh.simplify_quadric_decimation(face_count=max_faces)
    except ImportError as e:  # fast-simplification is a dependency; say so if it is missing
        raise ImportError(f"mesh simplification needs the fast-simplification package ({e})") from None
    if not len(out.faces):
        raise MeshLimitError(f"a mesh of {len(mesh.faces)} faces could not be simplified")
    return out


def nearest_surface_point(mesh: trimesh.Trimesh, point: np.ndarray) -> tuple[np.ndarray, int]:
    """The point of ``mesh`` nearest ``point`` : (3,) and the index of its face, in O(faces) time and memory.

    Same answer as ``trimesh.proximity.closest_point`` without building its r-tree (which costs more than
    the query for one point). Where several faces share the nearest point (an edge or a vertex), the face
    whose normal looks most towards ``point`` wins, as in trimesh.
    """
    p = np.asarray(point, dtype=float)
    # Only faces whose box is no farther than the nearest vertex can hold the nearest point.
    v = mesh.vertices
    bound = float(np.min(np.einsum("vi,vi->v", v - p, v - p)))
    tri_all = mesh.triangles
    gap = np.maximum(np.maximum(tri_all.min(axis=1) - p, p - tri_all.max(axis=1)), 0.0)
    cand = np.flatnonzero(np.einsum("fi,fi->f", gap, gap) <= bound * (1 + 1e-9) + 1e-18)
    tri = tri_all[cand]
    close = trimesh.triangles.closest_point(tri, np.broadcast_to(p, (len(tri), 3)).copy())
    d2 = np.einsum("fi,fi->f", close - p, close - p)
    best = int(np.argmin(d2))
    tied = np.flatnonzero(d2 - d2[best] < trimesh.tol.merge)
    if len(tied) > 1 and d2[best] > trimesh.tol.merge:
        dots = np.einsum("fi,fi->f", mesh.face_normals[cand[tied]], p - close[tied])
        best = int(tied[np.argmax(dots)])
    return close[best], int(cand[best])


def clear_cache() -> None:
    """Forget every cached mesh (tests, or after deleting bundles)."""
    _load_cached.cache_clear()
