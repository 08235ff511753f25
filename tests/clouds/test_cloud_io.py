"""Cloud files: every format round-trips with and without normals; every bad file is a clear CloudFormatError."""

from __future__ import annotations

import io
import struct
from pathlib import Path

import numpy as np
import pytest

from unigrasp.clouds.check import check_cloud
from unigrasp.clouds.io import FORMATS, read_cloud, write_cloud
from unigrasp.constants import MAX_CLOUD_POINTS
from unigrasp.errors import CloudFormatError

RNG = np.random.default_rng(0)
P = RNG.normal(size=(100, 3))
N = RNG.normal(size=(100, 3))
N /= np.linalg.norm(N, axis=1, keepdims=True)


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("binary", [True, False])
@pytest.mark.parametrize("with_normals", [True, False])
def test_round_trip(tmp_path: Path, fmt: str, binary: bool, with_normals: bool) -> None:
    path = tmp_path / f"cloud.{fmt}"
    write_cloud(path, P, N if with_normals else None, binary=binary)
    for source in (path, str(path), path.read_bytes()):
        points, normals = read_cloud(source)
        np.testing.assert_array_equal(points, P)  # float64 in every format: exact
        if with_normals:
            assert normals is not None
            np.testing.assert_allclose(normals, N, atol=1e-15)
        else:
            assert normals is None


def test_format_argument_overrides_suffix(tmp_path: Path) -> None:
    path = tmp_path / "cloud.dat"
    write_cloud(path, P, fmt="pcd")
    points, _ = read_cloud(path, fmt=".PCD")
    np.testing.assert_array_equal(points, P)
    with pytest.raises(CloudFormatError, match=r"unsupported cloud format '\.dat'"):
        read_cloud(path)
    bare = tmp_path / "cloud"  # no suffix: the content decides
    write_cloud(bare, P, N, fmt="ply")
    points, normals = read_cloud(bare)
    np.testing.assert_array_equal(points, P)
    assert normals is not None


def test_normals_are_normalised_on_read(tmp_path: Path) -> None:
    write_cloud(tmp_path / "c.npy", P, 3.0 * N)
    _, normals = read_cloud(tmp_path / "c.npy")
    assert normals is not None
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0)


def _ply(
    body: bytes,
    props: str = "property float x\nproperty float y\nproperty float z\n",
    n: int = 100,
    fmt: str = "binary_little_endian",
) -> bytes:
    return f"ply\nformat {fmt} 1.0\nelement vertex {n}\n{props}end_header\n".encode() + body


def _pcd(
    body: bytes, n: int = 100, data: str = "binary", fields: str = "x y z", size: str = "4 4 4", typ: str = "F F F"
) -> bytes:
    head = f"VERSION 0.7\nFIELDS {fields}\nSIZE {size}\nTYPE {typ}\nWIDTH {n}\nHEIGHT 1\nPOINTS {n}\nDATA {data}\n"
    return head.encode() + body


def _npy(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a, allow_pickle=True)
    return buf.getvalue()


F32 = P.astype("<f4").tobytes()
BAD_FILES = {
    # (bytes, fmt): message fragment
    "npy wrong shape": ((_npy(P[:, :2]), "npy"), r"shape \(N, 3\) or \(N, 6\), got \(100, 2\)"),
    "npy 4 columns": ((_npy(np.zeros((100, 4))), "npy"), r"got \(100, 4\)"),
    "npy pickle": ((_npy(np.array([{"a": 1}] * 3, dtype=object)), "npy"), "plain numbers, got dtype object"),
    "npy nan": ((_npy(np.where(np.arange(300).reshape(100, 3) == 7, np.nan, P)), "npy"), "the first is point 2"),
    "npy truncated": ((_npy(P)[:-40], "npy"), "truncated"),
    "npy garbage": ((b"\x93NUMPY\x09\x00garbage", "npy"), "not a readable NPY"),
    "npy too many": ((_npy(np.zeros((MAX_CLOUD_POINTS + 1, 3))), "npy"), f"more than the limit of {MAX_CLOUD_POINTS}"),
    "npy empty": ((_npy(np.zeros((0, 3))), "npy"), r"empty \(0 points\)"),
    "npy too few": ((_npy(P[:10]), "npy"), "10 points; at least 64"),
    "xyz ragged": ((b"1 2 3\n" * 70 + b"1 2\n", "xyz"), "row 71 has 2 values, expected 3"),
    "xyz 4 columns": ((b"1 2 3 4\n" * 70, "xyz"), "3 .* or 6 .* values, row 1 has 4"),
    "xyz not numbers": ((b"1 2 3\n" * 70 + b"1 x 3\n", "xyz"), "not a number"),
    "xyz inf": ((b"1 2 3\n" * 70 + b"1 inf 3\n", "xyz"), r"not finite \(NaN or inf\), the first is point 70"),
    "xyz binary": ((b"\xff\xfe\x00\x01" * 50, "xyz"), "not ASCII"),
    "xyz zero normal": ((b"1 2 3 0 0 1\n" * 70 + b"1 2 3 0 0 0\n", "xyz"), "zero length, the first is normal 70"),
    "ply no end_header": ((b"ply\nformat ascii 1.0\n" + b"comment x\n" * 9000, "ply"), "no 'end_header'"),
    "ply not ply": ((b"plx\n", "ply"), "must start with 'ply'"),
    "ply big endian": ((_ply(F32, fmt="binary_big_endian"), "ply"), "big endian PLY is not supported"),
    "ply no z": ((_ply(F32, props="property float x\nproperty float y\n"), "ply"), r"lacks properties \['z'\]"),
    "ply truncated": ((_ply(F32[:-4]), "ply"), "binary PLY is truncated"),
    "ply too many": ((_ply(F32, n=10**9), "ply"), "1000000000 points, more than the limit"),
    "ply bad count": ((_ply(F32).replace(b"vertex 100", b"vertex -5"), "ply"), "bad element line"),
    "ply bad type": ((_ply(F32, props="property quad x\n"), "ply"), "bad property line"),
    "ply unknown keyword": ((_ply(F32, props="eval x\n"), "ply"), "unknown keyword 'eval'"),
    "ply partial normals": (
        (_ply(F32, props="property float x\nproperty float y\nproperty float z\nproperty float nx\n"), "ply"),
        "some of nx ny nz",
    ),
    "ply list vertex": ((_ply(F32, props="property list uchar int x\n"), "ply"), "list properties"),
    "ply ascii short": ((_ply(b"1 2 3\n" * 10, fmt="ascii"), "ply"), "100 vertex rows declared, 10 found"),
    "ply no vertex": ((b"ply\nformat ascii 1.0\nelement face 0\nend_header\n", "ply"), "no 'vertex' element"),
    "pcd compressed": ((_pcd(F32, data="binary_compressed"), "pcd"), "binary_compressed is not supported"),
    "pcd mismatch": ((_pcd(F32, size="4 4"), "pcd"), "FIELDS has 3 entries but SIZE 2"),
    "pcd no y": ((_pcd(F32, fields="x q z"), "pcd"), r"lacks fields \['y'\]"),
    "pcd truncated": ((_pcd(F32[:-1]), "pcd"), "binary PCD is truncated"),
    "pcd too many": ((_pcd(F32, n=MAX_CLOUD_POINTS + 1), "pcd"), "more than the limit"),
    "pcd bad type": ((_pcd(F32, typ="F F Q"), "pcd"), "unsupported TYPE Q"),
    "pcd no data": ((b"VERSION 0.7\nFIELDS x y z\n", "pcd"), "no DATA line"),
    "pcd unknown": ((_pcd(F32).replace(b"HEIGHT", b"IMPORT"), "pcd"), "unknown keyword 'IMPORT'"),
    "pcd ascii nan": ((_pcd(b"1 2 3\n" * 99 + b"nan nan nan\n", data="ascii"), "pcd"), "the first is point 99"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_files_give_clear_errors(case: str) -> None:
    (data, fmt), message = BAD_FILES[case]
    with pytest.raises(CloudFormatError, match=message):
        read_cloud(data, fmt)
    if data.startswith((b"ply", b"\x93NUMPY", b"VERSION")):  # the same when the format is sniffed
        with pytest.raises(CloudFormatError, match=message):
            read_cloud(data)


def test_pcd_skips_other_fields_and_reads_ascii() -> None:
    rows = np.concatenate([P, np.arange(100)[:, None], N, np.ones((100, 1))], axis=1)
    body = "\n".join(" ".join(repr(float(v)) for v in r) for r in rows).encode()
    data = _pcd(
        body,
        data="ascii",
        fields="x y z rgb normal_x normal_y normal_z curvature",
        size="4 4 4 4 4 4 4 4",
        typ="F F F U F F F F",
    )
    points, normals = read_cloud(data)
    np.testing.assert_array_equal(points, P)
    assert normals is not None
    np.testing.assert_allclose(normals, N)


def test_binary_ply_with_extra_properties_and_faces() -> None:
    rec = np.zeros(100, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "u1")])
    rec["x"], rec["y"], rec["z"] = P.T
    props = "property float x\nproperty float y\nproperty float z\nproperty uchar red\n"
    data = _ply(rec.tobytes() + struct.pack("<B3i", 3, 0, 1, 2), props=props).replace(
        b"end_header", b"element face 1\nproperty list uchar int vertex_indices\nend_header"
    )
    points, normals = read_cloud(data, "ply")
    np.testing.assert_allclose(points, P.astype(np.float32))
    assert normals is None


def test_file_limits(tmp_path: Path) -> None:
    with pytest.raises(CloudFormatError, match=r"cannot read cloud file 'missing\.ply'"):
        read_cloud(tmp_path / "missing.ply")
    (tmp_path / "empty.xyz").write_bytes(b"")
    with pytest.raises(CloudFormatError, match=r"is empty \(0 bytes\)"):
        read_cloud(tmp_path / "empty.xyz")
    (tmp_path / "big.xyz").write_bytes(b"0" * (70 * 1024 + 512 * 100))
    with pytest.raises(CloudFormatError, match="more than the limit of"):
        read_cloud(tmp_path / "big.xyz", max_points=100)
    with pytest.raises(CloudFormatError, match="more than the limit of 50"):
        read_cloud(b"1 2 3\n" * 70, max_points=50, min_points=1)


def test_check_cloud_arrays() -> None:
    with pytest.raises(CloudFormatError, match=r"shape \(N, 3\), got \(100, 2\)"):
        check_cloud(P[:, :2])
    with pytest.raises(CloudFormatError, match="must be numbers"):
        check_cloud(np.array([["a", "b", "c"]] * 100))
    with pytest.raises(CloudFormatError, match="must be an"):
        check_cloud([[1, 2, 3], [1, 2]])
    with pytest.raises(CloudFormatError, match="same shape as points"):
        check_cloud(P, N[:50])
    points, normals = check_cloud(P.tolist(), N.tolist())
    assert points.dtype == np.float64 and normals is not None and normals.shape == (100, 3)
