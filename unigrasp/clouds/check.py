"""Checking point clouds that come from outside: arrays from a request body or values parsed from a file.

Everything here raises :class:`~unigrasp.errors.CloudFormatError` with a message that says what to fix.
The limits on untrusted headers live here so that every parser applies the same ones.
"""

from __future__ import annotations

import numpy as np

from unigrasp.constants import MAX_CLOUD_POINTS, MIN_CLOUD_POINTS
from unigrasp.errors import CloudFormatError, ImplausibleCloudError

#: A text header (PLY, PCD) longer than this, or with more lines, is refused.
MAX_HEADER_BYTES = 64 * 1024
MAX_HEADER_LINES = 256

#: Bytes allowed per point in a file (generous: an ASCII PCD with colour, curvature and labels fits).
MAX_BYTES_PER_POINT = 512

#: A cloud wider than this is not an object in metres (millimetres, almost certainly).
MAX_SPAN_M = 2.0
#: A cloud narrower than this is not a graspable object in metres either (kilometres? a single point?).
MIN_SPAN_M = 0.005


def max_file_bytes(max_points: int) -> int:
    """The largest cloud file accepted for a point limit: header plus MAX_BYTES_PER_POINT per point."""
    return MAX_HEADER_BYTES + MAX_BYTES_PER_POINT * max_points


def check_count(n: int, max_points: int, what: str) -> None:
    """Refuse a declared point count before anything is allocated for it."""
    if n < 0:
        raise CloudFormatError(f"{what} declares a negative point count ({n})")
    if n > max_points:
        raise CloudFormatError(f"{what} has {n} points, more than the limit of {max_points}; downsample it first")


def check_cloud(
    points: object,
    normals: object | None = None,
    *,
    min_points: int = MIN_CLOUD_POINTS,
    max_points: int = MAX_CLOUD_POINTS,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Validate a cloud and return it as float64, with unit normals.

    points : (N, 3) float, finite, min_points <= N <= max_points.
    normals : (N, 3) float, finite and nonzero, or None. Returned normalised to unit length.
    Raises CloudFormatError on a wrong shape, a non-numeric value, NaN/inf, an empty or too large cloud.
    """
    P = _as_float_array(points, "points")
    if P.ndim != 2 or P.shape[1] != 3:
        raise CloudFormatError(f"points must have shape (N, 3), got {P.shape}")
    n = P.shape[0]
    if n == 0:
        raise CloudFormatError("the cloud is empty (0 points)")
    if n < min_points:
        raise CloudFormatError(f"the cloud has {n} points; at least {min_points} are needed")
    if n > max_points:
        raise CloudFormatError(f"the cloud has {n} points, more than the limit of {max_points}; downsample it first")
    _check_finite(P, "point")
    if normals is None:
        return P, None
    N = _as_float_array(normals, "normals")
    if N.shape != P.shape:
        raise CloudFormatError(f"normals must have the same shape as points {P.shape}, got {N.shape}")
    _check_finite(N, "normal")
    length = np.linalg.norm(N, axis=1)
    zero = np.flatnonzero(length < 1e-12)
    if zero.size:
        raise CloudFormatError(f"{zero.size} normals have zero length, the first is normal {int(zero[0])}")
    return P, N / length[:, None]


def units_problem(points: np.ndarray) -> str | None:
    """Why a well-formed cloud (N, 3) cannot be an object in metres (its span), or None when it can.

    The one units check: the service refuses such a cloud (:func:`check_units`), the planner's
    command line says it in its hint (:mod:`unigrasp.grasp.explain`).
    """
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    span = float(np.ptp(P, axis=0).max()) if len(P) else 0.0
    if span > MAX_SPAN_M:
        return (f"the cloud spans {span:.3g} units; objects are sent in metres and this one would be "
                f"{span:.3g} m across (more than {MAX_SPAN_M:g} m): it is almost certainly in millimetres, "
                "divide the points by 1000")
    if span < MIN_SPAN_M:
        return (f"the cloud spans only {span:.3g} units; in metres that is smaller than {MIN_SPAN_M * 1e3:g} mm, "
                "too small to grasp: send points in metres (if they are in another unit, convert them)")
    return None


def check_units(points: np.ndarray) -> None:
    """Raise :class:`~unigrasp.errors.ImplausibleCloudError` when the cloud cannot be an object in metres."""
    problem = units_problem(points)
    if problem is not None:
        raise ImplausibleCloudError(problem)


def parse_rows(lines: list[str], n_cols: int, what: str) -> np.ndarray:
    """Parse whitespace- (or comma-) separated text rows that must each hold n_cols numbers.

    lines : M strings -> (M, n_cols) float64. The row count is the caller's to cap beforehand.
    """
    rows = [line.replace(",", " ").split() for line in lines]
    for i, row in enumerate(rows):
        if len(row) != n_cols:
            raise CloudFormatError(f"{what}: row {i + 1} has {len(row)} values, expected {n_cols}")
    try:
        table = np.array(rows, dtype=np.float64)
    except ValueError as e:
        raise CloudFormatError(f"{what}: a value is not a number ({e})") from None
    return table.reshape(len(rows), n_cols)


def decode_ascii(data: bytes, what: str) -> str:
    """Decode text that must be ASCII (headers, ASCII bodies); a binary blob gets a clear error."""
    try:
        return data.decode("ascii")
    except UnicodeDecodeError as e:
        raise CloudFormatError(f"{what} is not ASCII text (byte {e.start}); is it a binary file?") from None


def _as_float_array(a: object, what: str) -> np.ndarray:
    try:
        arr = np.asarray(a)
    except (ValueError, TypeError) as e:
        raise CloudFormatError(f"{what} must be an (N, 3) array of numbers ({e})") from None
    if arr.dtype.kind not in "biuf":
        raise CloudFormatError(f"{what} must be numbers, got dtype {arr.dtype}")
    return arr.astype(np.float64)


def _check_finite(a: np.ndarray, what: str) -> None:
    bad = np.flatnonzero(~np.isfinite(a).all(axis=1))
    if bad.size:
        raise CloudFormatError(
            f"{bad.size} {what}s are not finite (NaN or inf), the first is {what} {int(bad[0])}; remove them"
        )


def columns_to_cloud(cols: dict[str, np.ndarray], normal_names: tuple[str, str, str]
                     ) -> tuple[np.ndarray, np.ndarray | None]:
    """Named columns (x, y, z and maybe the three normal fields) -> points (N, 3), normals (N, 3) or None."""
    points = np.stack([cols["x"], cols["y"], cols["z"]], axis=1)
    normals = np.stack([cols[c] for c in normal_names], axis=1) if all(c in cols for c in normal_names) else None
    return points, normals


def encode_table(head: bytes, table: np.ndarray, binary: bool) -> bytes:
    """A text header followed by the rows of table (N, C) as little-endian doubles or as exact ASCII."""
    if binary:
        return head + np.ascontiguousarray(table, dtype="<f8").tobytes()
    rows = "\n".join(" ".join(repr(float(v)) for v in row) for row in table)
    return head + (rows + "\n").encode("ascii")
