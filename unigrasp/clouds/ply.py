"""PLY point clouds: ASCII and binary little endian, element ``vertex`` with x y z [nx ny nz].

The header is untrusted: its size is capped, every keyword is checked, the vertex count is refused
before anything is allocated for it, and binary data must be as long as the header says.
Elements before ``vertex`` are skipped (in binary PLY only if they have no list properties).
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

#: PLY scalar type names -> numpy type codes (both the classic and the sized names).
_TYPES = {
    "char": "i1", "uchar": "u1", "short": "i2", "ushort": "u2", "int": "i4", "uint": "u4",
    "float": "f4", "double": "f8", "int8": "i1", "uint8": "u1", "int16": "i2", "uint16": "u2",
    "int32": "i4", "uint32": "u4", "float32": "f4", "float64": "f8",
}  # fmt: skip

_NORMALS = ("nx", "ny", "nz")


class _Element:
    def __init__(self, name: str, count: int) -> None:
        self.name = name
        self.count = count
        self.props: list[tuple[str, str | None]] = []  # (name, numpy code or None for a list)

    def dtype(self) -> np.dtype:
        if any(code is None for _, code in self.props):
            raise CloudFormatError(f"PLY element '{self.name}' has list properties; binary PLY cannot skip them")
        names = [name for name, _ in self.props]
        if len(set(names)) != len(names):
            raise CloudFormatError(f"PLY element '{self.name}' repeats a property name")
        return np.dtype([(name, "<" + str(code)) for name, code in self.props])


def parse_ply(data: bytes, max_points: int) -> tuple[np.ndarray, np.ndarray | None]:
    """Points (N, 3) and normals (N, 3) or None from PLY bytes; N is checked against max_points."""
    if not data.startswith(b"ply"):
        raise CloudFormatError("not a PLY file: it must start with 'ply'")
    end = data.find(b"end_header", 0, MAX_HEADER_BYTES)
    if end < 0:
        raise CloudFormatError(f"PLY header has no 'end_header' within its first {MAX_HEADER_BYTES} bytes")
    nl = data.find(b"\n", end)
    body = data[nl + 1 :] if nl >= 0 else b""
    fmt, elements = _parse_header(decode_ascii(data[:end], "PLY header"))
    index = next((i for i, e in enumerate(elements) if e.name == "vertex"), None)
    if index is None:
        raise CloudFormatError("PLY file has no 'vertex' element")
    vertex = elements[index]
    check_count(vertex.count, max_points, "PLY file")
    names = [name for name, _ in vertex.props]
    if any(code is None for _, code in vertex.props):
        raise CloudFormatError("PLY vertex element has list properties; a point cloud has only scalars")
    missing = [c for c in "xyz" if c not in names]
    if missing:
        raise CloudFormatError(f"PLY vertex element lacks properties {missing}; it needs x y z")
    has = [c in names for c in _NORMALS]
    if any(has) and not all(has):
        raise CloudFormatError("PLY vertex element has some of nx ny nz but not all three")
    if fmt == "ascii":
        skip = sum(e.count for e in elements[:index])
        lines = [ln for ln in decode_ascii(body, "PLY body").splitlines() if ln.strip()]
        if len(lines) < skip + vertex.count:
            raise CloudFormatError(
                f"PLY body is truncated: {vertex.count} vertex rows declared, {max(0, len(lines) - skip)} found"
            )
        table = parse_rows(lines[skip : skip + vertex.count], len(names), "PLY vertex data")
        cols = {name: table[:, i] for i, name in enumerate(names)}
    else:
        offset = sum(e.count * e.dtype().itemsize for e in elements[:index])
        dtype = vertex.dtype()
        need = offset + vertex.count * dtype.itemsize
        if len(body) < need:
            raise CloudFormatError(f"binary PLY is truncated: {need} bytes of data expected, {len(body)} found")
        rec = np.frombuffer(body, dtype=dtype, count=vertex.count, offset=offset)
        cols = {name: rec[name].astype(np.float64) for name in names}
    return columns_to_cloud(cols, _NORMALS)


def format_ply(points: np.ndarray, normals: np.ndarray | None, binary: bool = True) -> bytes:
    """PLY bytes for points (N, 3) and optional normals (N, 3), as doubles."""
    names = ["x", "y", "z"] + (list(_NORMALS) if normals is not None else [])
    table = points if normals is None else np.concatenate([points, normals], axis=1)
    header = [
        "ply",
        f"format {'binary_little_endian' if binary else 'ascii'} 1.0",
        "comment written by unigrasp",
        f"element vertex {len(points)}",
        *[f"property double {n}" for n in names],
        "end_header",
    ]
    return encode_table(("\n".join(header) + "\n").encode("ascii"), table, binary)


def _parse_header(text: str) -> tuple[str, list[_Element]]:
    lines = text.splitlines()
    if len(lines) > MAX_HEADER_LINES:
        raise CloudFormatError(f"PLY header has {len(lines)} lines, more than {MAX_HEADER_LINES}")
    fmt: str | None = None
    elements: list[_Element] = []
    for i, line in enumerate(lines[1:], start=2):
        tok = line.split()
        if not tok or tok[0] in ("comment", "obj_info"):
            continue
        if tok[0] == "format":
            if len(tok) != 3 or tok[1] not in ("ascii", "binary_little_endian", "binary_big_endian"):
                raise CloudFormatError(f"PLY header line {i}: bad format line {line!r}")
            if tok[1] == "binary_big_endian":
                raise CloudFormatError("binary big endian PLY is not supported; save it as little endian or ASCII")
            fmt = tok[1]
        elif tok[0] == "element":
            if len(tok) != 3 or not tok[2].isdigit():
                raise CloudFormatError(f"PLY header line {i}: bad element line {line!r}")
            elements.append(_Element(tok[1], int(tok[2])))
        elif tok[0] == "property":
            if not elements:
                raise CloudFormatError(f"PLY header line {i}: property before any element")
            if len(tok) == 5 and tok[1] == "list":
                elements[-1].props.append((tok[4], None))
            elif len(tok) == 3 and tok[1] in _TYPES:
                elements[-1].props.append((tok[2], _TYPES[tok[1]]))
            else:
                raise CloudFormatError(f"PLY header line {i}: bad property line {line!r}")
        else:
            raise CloudFormatError(f"PLY header line {i}: unknown keyword {tok[0]!r}")
    if fmt is None:
        raise CloudFormatError("PLY header has no 'format' line")
    return fmt, elements
