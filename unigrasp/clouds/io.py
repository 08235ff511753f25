"""Reading and writing point cloud files: PLY, PCD, NPY and XYZ, points with optional normals.

Uploaded bytes are hostile: the file size is capped before it is read, headers are parsed by hand with
limits (never ``eval``, never pickles), declared point counts are refused before allocation, and the
result goes through :func:`~unigrasp.clouds.check.check_cloud` (shape, NaN/inf, empty, too many points).
Every failure is a :class:`~unigrasp.errors.CloudFormatError` whose message says what was wrong.

Formats:
- PLY: ASCII or binary little endian; element ``vertex`` with x y z [nx ny nz].
- PCD: DATA ascii or binary; fields x y z [normal_x normal_y normal_z].
- NPY: one float array (N, 3) (points) or (N, 6) (points then normals); ``allow_pickle=False``.
- XYZ: text, 3 or 6 numbers per row (spaces or commas), ``#`` comments.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np

from unigrasp.clouds.check import check_cloud, check_count, decode_ascii, max_file_bytes, parse_rows
from unigrasp.clouds.pcd import format_pcd, parse_pcd
from unigrasp.clouds.ply import format_ply, parse_ply
from unigrasp.constants import MAX_CLOUD_POINTS, MIN_CLOUD_POINTS
from unigrasp.errors import CloudFormatError

FORMATS = ("ply", "pcd", "npy", "xyz")

Source = str | os.PathLike[str] | bytes


def read_cloud(
    source: Source,
    fmt: str | None = None,
    *,
    min_points: int = MIN_CLOUD_POINTS,
    max_points: int = MAX_CLOUD_POINTS,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Read a cloud from a path or from the bytes of an upload.

    source : a path, or the file's bytes. fmt : one of FORMATS (a leading dot is fine); by default the
    path's suffix, or (bytes, no suffix) what the content looks like.
    Returns points : (N, 3) float64 and normals : (N, 3) float64 unit vectors, or None when the file has none.
    Raises CloudFormatError for an unreadable, unsupported, malformed, empty or too large cloud.
    """
    limit = max_file_bytes(max_points)
    if isinstance(source, bytes | bytearray | memoryview):
        data = bytes(source)
        name = "upload"
    else:
        path = Path(source)
        name = path.name
        data = _read_capped(path, limit)
        if fmt is None and path.suffix:
            fmt = path.suffix
    if len(data) > limit:
        raise CloudFormatError(f"cloud file is {len(data)} bytes, more than the limit of {limit}")
    if not data:
        raise CloudFormatError(f"cloud file {name!r} is empty (0 bytes)")
    kind = _normalise_format(fmt) if fmt else _sniff(data)
    if kind == "ply":
        points, normals = parse_ply(data, max_points)
    elif kind == "pcd":
        points, normals = parse_pcd(data, max_points)
    elif kind == "npy":
        points, normals = _parse_npy(data, max_points)
    else:
        points, normals = _parse_xyz(data, max_points)
    return check_cloud(points, normals, min_points=min_points, max_points=max_points)


def write_cloud(
    path: str | os.PathLike[str],
    points: np.ndarray,
    normals: np.ndarray | None = None,
    *,
    fmt: str | None = None,
    binary: bool = True,
) -> None:
    """Write points (N, 3) and optional normals (N, 3) to path, in the format of its suffix (or fmt).

    PLY and PCD are written binary unless binary=False; values are float64 in every format, so
    read_cloud(write_cloud(...)) gives the same numbers back (normals come back unit length).
    """
    path = Path(path)
    kind = _normalise_format(fmt or path.suffix)
    P, N = check_cloud(points, normals, min_points=1, max_points=np.iinfo(np.int64).max)
    if kind == "ply":
        data = format_ply(P, N, binary=binary)
    elif kind == "pcd":
        data = format_pcd(P, N, binary=binary)
    elif kind == "npy":
        buf = io.BytesIO()
        np.save(buf, P if N is None else np.concatenate([P, N], axis=1), allow_pickle=False)
        data = buf.getvalue()
    else:
        table = P if N is None else np.concatenate([P, N], axis=1)
        data = ("\n".join(" ".join(repr(float(v)) for v in row) for row in table) + "\n").encode("ascii")
    path.write_bytes(data)


def _read_capped(path: Path, limit: int) -> bytes:
    try:
        size = path.stat().st_size
        if size > limit:
            raise CloudFormatError(f"cloud file {path.name!r} is {size} bytes, more than the limit of {limit}")
        with path.open("rb") as f:
            return f.read(limit + 1)
    except OSError as e:
        raise CloudFormatError(f"cannot read cloud file {path.name!r}: {e.strerror or e}") from None


def _normalise_format(fmt: str) -> str:
    kind = fmt.lower().lstrip(".")
    if kind not in FORMATS:
        shown = fmt or "(no suffix)"
        raise CloudFormatError(f"unsupported cloud format {shown!r}; use one of {', '.join('.' + f for f in FORMATS)}")
    return kind


def _sniff(data: bytes) -> str:
    """The format of bytes without a name: by magic numbers and PCD keywords, else XYZ text."""
    head = data[:256].lstrip()
    if head.startswith(b"ply"):
        return "ply"
    if head.startswith(b"\x93NUMPY"):
        return "npy"
    if head.startswith((b"# .PCD", b"VERSION", b"FIELDS")):
        return "pcd"
    return "xyz"


def _parse_npy(data: bytes, max_points: int) -> tuple[np.ndarray, np.ndarray | None]:
    """NPY: the header is read first (numpy parses it with a literal parser, not eval) and checked."""
    f = io.BytesIO(data)
    try:
        version = np.lib.format.read_magic(f)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(f)
        elif version in ((2, 0), (3, 0)):
            shape, _, dtype = np.lib.format.read_array_header_2_0(f)
        else:
            raise CloudFormatError(f"unsupported NPY version {version}")
    except (ValueError, OSError) as e:
        raise CloudFormatError(f"not a readable NPY file: {e}") from None
    if dtype.kind not in "iuf" or dtype.names is not None or dtype.subdtype is not None:
        raise CloudFormatError(f"NPY array must hold plain numbers, got dtype {dtype}")
    if len(shape) != 2 or shape[1] not in (3, 6):
        raise CloudFormatError(f"NPY array must have shape (N, 3) or (N, 6), got {tuple(shape)}")
    check_count(int(shape[0]), max_points, "NPY file")
    need = f.tell() + shape[0] * shape[1] * dtype.itemsize
    if len(data) < need:
        raise CloudFormatError(f"NPY file is truncated: {need} bytes expected, {len(data)} found")
    try:
        table = np.load(io.BytesIO(data), allow_pickle=False)
    except (ValueError, OSError) as e:
        raise CloudFormatError(f"not a readable NPY file: {e}") from None
    table = np.asarray(table, dtype=np.float64)
    return table[:, :3], (table[:, 3:] if table.shape[1] == 6 else None)


def _parse_xyz(data: bytes, max_points: int) -> tuple[np.ndarray, np.ndarray | None]:
    text = decode_ascii(data, "XYZ file")
    lines = [ln for ln in (raw.split("#", 1)[0].strip() for raw in text.splitlines()) if ln]
    check_count(len(lines), max_points, "XYZ file")
    if not lines:
        return np.zeros((0, 3)), None
    n_cols = len(lines[0].replace(",", " ").split())
    if n_cols not in (3, 6):
        raise CloudFormatError(f"XYZ rows must have 3 (x y z) or 6 (x y z nx ny nz) values, row 1 has {n_cols}")
    table = parse_rows(lines, n_cols, "XYZ file")
    return table[:, :3], (table[:, 3:] if n_cols == 6 else None)
