"""PCD point clouds (PCL's format): DATA ascii and binary, fields x y z [normal_x normal_y normal_z].

Other fields (rgb, curvature, ...) are read past. ``binary_compressed`` is refused with a clear message.
The header is untrusted: its size is capped, SIZE/TYPE/COUNT must agree with FIELDS, the point count
is refused before anything is allocated for it, and binary data must be as long as the header says.
Binary PCD is taken as little endian (PCL writes the host's order, which is little endian in practice).
"""

from __future__ import annotations

import numpy as np

from unigrasp.clouds.check import (
    MAX_HEADER_BYTES,
    MAX_HEADER_LINES,
    check_count,
    columns_to_cloud,
    decode_ascii,
    encode_table,
    parse_rows,
)
from unigrasp.errors import CloudFormatError

_NORMALS = ("normal_x", "normal_y", "normal_z")
_KEYS = ("VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA")
_CODES = {("F", 4): "f4", ("F", 8): "f8", ("I", 1): "i1", ("I", 2): "i2", ("I", 4): "i4", ("I", 8): "i8",
          ("U", 1): "u1", ("U", 2): "u2", ("U", 4): "u4", ("U", 8): "u8"}  # fmt: skip


def parse_pcd(data: bytes, max_points: int) -> tuple[np.ndarray, np.ndarray | None]:
    """Points (N, 3) and normals (N, 3) or None from PCD bytes; N is checked against max_points."""
    header, body = _split_header(data)
    fields = header.get("FIELDS")
    if not fields:
        raise CloudFormatError("PCD header has no FIELDS line")
    n_fields = len(fields)
    sizes = _ints(header.get("SIZE"), "SIZE")
    types = header.get("TYPE") or []
    counts = _ints(header.get("COUNT"), "COUNT") if "COUNT" in header else [1] * n_fields
    if not (len(sizes) == len(types) == len(counts) == n_fields):
        raise CloudFormatError(
            f"PCD header: FIELDS has {n_fields} entries but SIZE {len(sizes)}, TYPE {len(types)}, COUNT {len(counts)}"
        )
    if any(c < 1 for c in counts):
        raise CloudFormatError("PCD header: every COUNT must be at least 1")
    missing = [c for c in "xyz" if c not in fields]
    if missing:
        raise CloudFormatError(f"PCD file lacks fields {missing}; it needs x y z")
    has = [c in fields for c in _NORMALS]
    if any(has) and not all(has):
        raise CloudFormatError("PCD file has some of normal_x normal_y normal_z but not all three")
    wanted = ["x", "y", "z", *(_NORMALS if all(has) else ())]
    for name in wanted:
        if counts[fields.index(name)] != 1:
            raise CloudFormatError(f"PCD field {name} must have COUNT 1")
    n = _point_count(header)
    check_count(n, max_points, "PCD file")
    mode = (header.get("DATA") or [""])[0].lower()
    if mode == "ascii":
        lines = [ln for ln in decode_ascii(body, "PCD body").splitlines() if ln.strip()]
        if len(lines) < n:
            raise CloudFormatError(f"PCD body is truncated: {n} points declared, {len(lines)} rows found")
        table = parse_rows(lines[:n], sum(counts), "PCD data")
        start = np.concatenate([[0], np.cumsum(counts)[:-1]])
        cols = {name: table[:, start[fields.index(name)]] for name in wanted}
    elif mode == "binary":
        dtype = _dtype(fields, sizes, types, counts)
        if len(body) < n * dtype.itemsize:
            raise CloudFormatError(f"binary PCD is truncated: {n * dtype.itemsize} bytes expected, {len(body)} found")
        rec = np.frombuffer(body, dtype=dtype, count=n)
        cols = {name: rec[f"f{fields.index(name)}"].astype(np.float64) for name in wanted}
    elif mode == "binary_compressed":
        raise CloudFormatError("PCD DATA binary_compressed is not supported; save it as binary or ascii")
    else:
        raise CloudFormatError(f"PCD header: DATA must be ascii or binary, got {mode!r}")
    return columns_to_cloud(cols, _NORMALS)


def format_pcd(points: np.ndarray, normals: np.ndarray | None, binary: bool = True) -> bytes:
    """PCD v0.7 bytes for points (N, 3) and optional normals (N, 3), as doubles (SIZE 8, TYPE F)."""
    names = ["x", "y", "z"] + (list(_NORMALS) if normals is not None else [])
    table = points if normals is None else np.concatenate([points, normals], axis=1)
    k = len(names)
    header = [
        "# .PCD v0.7 - Point Cloud Data file format (written by unigrasp)",
        "VERSION 0.7",
        "FIELDS " + " ".join(names),
        "SIZE " + " ".join(["8"] * k),
        "TYPE " + " ".join(["F"] * k),
        "COUNT " + " ".join(["1"] * k),
        f"WIDTH {len(points)}",
        "HEIGHT 1",
        "VIEWPOINT 0 0 0 1 0 0 0",
        f"POINTS {len(points)}",
        f"DATA {'binary' if binary else 'ascii'}",
    ]
    return encode_table(("\n".join(header) + "\n").encode("ascii"), table, binary)


def _split_header(data: bytes) -> tuple[dict[str, list[str]], bytes]:
    """Header keyword -> values, and the bytes after the DATA line."""
    header: dict[str, list[str]] = {}
    pos = 0
    for _ in range(MAX_HEADER_LINES):
        nl = data.find(b"\n", pos, MAX_HEADER_BYTES)
        if nl < 0:
            break
        line = decode_ascii(data[pos:nl], "PCD header").strip()
        pos = nl + 1
        if not line or line.startswith("#"):
            continue
        key, *values = line.split()
        if key.upper() not in _KEYS:
            raise CloudFormatError(f"PCD header: unknown keyword {key!r} (is this a PCD file?)")
        header[key.upper()] = values
        if key.upper() == "DATA":
            return header, data[pos:]
    raise CloudFormatError(
        f"PCD header has no DATA line within its first {MAX_HEADER_LINES} lines / {MAX_HEADER_BYTES} bytes"
    )


def _ints(values: list[str] | None, key: str) -> list[int]:
    if values is None:
        raise CloudFormatError(f"PCD header has no {key} line")
    try:
        return [int(v) for v in values]
    except ValueError:
        raise CloudFormatError(f"PCD header: {key} must be integers, got {values}") from None


def _point_count(header: dict[str, list[str]]) -> int:
    if "POINTS" in header:
        n = _ints(header["POINTS"], "POINTS")
        if len(n) != 1:
            raise CloudFormatError("PCD header: POINTS must be a single integer")
        return n[0]
    w, h = _ints(header.get("WIDTH"), "WIDTH"), _ints(header.get("HEIGHT", ["1"]), "HEIGHT")
    if len(w) != 1 or len(h) != 1:
        raise CloudFormatError("PCD header: WIDTH and HEIGHT must be single integers")
    return w[0] * h[0]


def _dtype(fields: list[str], sizes: list[int], types: list[str], counts: list[int]) -> np.dtype:
    parts = []
    for i, (size, typ, count) in enumerate(zip(sizes, types, counts, strict=True)):
        code = _CODES.get((typ.upper(), size))
        if code is None:
            raise CloudFormatError(f"PCD field {fields[i]!r}: unsupported TYPE {typ} with SIZE {size}")
        parts.append((f"f{i}", "<" + code, (count,)) if count > 1 else (f"f{i}", "<" + code))
    return np.dtype(parts)
