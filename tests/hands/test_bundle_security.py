"""Hostile hand uploads are refused with typed errors, and nothing is written outside the work folder."""

from __future__ import annotations

import io
import os
import stat
import struct
import tarfile
import zipfile
from pathlib import Path

import pytest
import trimesh

from unigrasp.errors import (
    BundleLimitError,
    HandFormatError,
    MeshLimitError,
    UnsafeBundleError,
    UnsupportedFormatError,
)
from unigrasp.hands.upload.archives import copy_capped
from unigrasp.hands.upload.bundle import Bundle, open_bundle
from unigrasp.hands.upload.limits import BundleLimits
from unigrasp.hands.upload.meshes import clear_cache, load_mesh
from unigrasp.hands.upload.xml_safety import check_xml, detect_format, file_references, parse_xml

MiB = 1024 * 1024


# -- fixtures made in code -----------------------------------------------------------------------------


def urdf(mesh_ref: str | None = "package://mypkg/meshes/a.stl", name: str = "hand") -> str:
    geom = f'<mesh filename="{mesh_ref}"/>' if mesh_ref is not None else '<box size="0.1 0.1 0.1"/>'
    return (
        f'<?xml version="1.0"?>\n<robot name="{name}">\n'
        f'  <link name="palm"><collision><geometry>{geom}</geometry></collision></link>\n'
        "</robot>\n"
    )


def mjcf(mesh_file: str = "a.stl", meshdir: str | None = "meshes", include: str | None = None) -> str:
    compiler = f'<compiler meshdir="{meshdir}"/>' if meshdir else ""
    inc = f'<include file="{include}"/>' if include else ""
    return (
        f'<mujoco model="hand">{compiler}<asset><mesh name="a" file="{mesh_file}"/></asset>{inc}'
        '<worldbody><body name="palm"><geom type="mesh" mesh="a"/></body></worldbody></mujoco>'
    )


def stl_bytes(faces: int = 12) -> bytes:
    box = trimesh.creation.box((0.02, 0.02, 0.02))
    data = box.export(file_type="stl")
    assert faces == 12
    return bytes(data)


def make_zip(members: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(zipfile.ZipInfo(name), data, compress_type=zipfile.ZIP_DEFLATED)
    return buf.getvalue()


def make_tar(members: dict[str, bytes], links: dict[str, tuple[bytes, str]] | None = None) -> bytes:
    """A .tar.gz; ``links`` maps member name -> (tar type, link target)."""
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tf:
        for name, data in members.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tf.addfile(info, io.BytesIO(data))
        for name, (kind, target) in (links or {}).items():
            info = tarfile.TarInfo(name)
            info.type = kind
            info.linkname = target
            tf.addfile(info)
    return buf.getvalue()


def good_members(ref: str = "package://mypkg/meshes/a.stl") -> dict[str, bytes]:
    return {"mypkg/hand.urdf": urdf(ref).encode(), "mypkg/meshes/a.stl": stl_bytes()}


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    w = tmp_path / "work"
    w.mkdir()
    return w


def outside(tmp_path: Path) -> set[Path]:
    """Everything under tmp_path except the work folder."""
    return {p for p in tmp_path.rglob("*") if not p.is_relative_to(tmp_path / "work")}


def refuse(
    tmp_path: Path,
    workdir: Path,
    data: bytes,
    filename: str,
    error: type[Exception],
    word: str,
    limits: BundleLimits | None = None,
) -> None:
    """Open ``data``, expect ``error`` with ``word`` in its message, and no file left anywhere."""
    before = outside(tmp_path)
    with pytest.raises(error) as info:
        open_bundle(data, filename, limits=limits or BundleLimits(), workdir=workdir)
    assert word.lower() in str(info.value).lower(), str(info.value)
    assert outside(tmp_path) == before
    assert list(workdir.iterdir()) == []  # the half-unpacked folder was removed
    assert not (tmp_path / "evil.txt").exists()


# -- XML gate ------------------------------------------------------------------------------------------

XXE = """<?xml version="1.0"?>
<!DOCTYPE robot [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>
<robot name="&xxe;"><link name="palm"/></robot>"""

LAUGHS = (
    '<?xml version="1.0"?>\n<!DOCTYPE lolz [\n <!ENTITY lol "lol">\n'
    + "".join(f' <!ENTITY lol{i} "{("&lol" + str(i - 1) + ";") * 10}">\n' for i in range(1, 10)).replace(
        "&lol0;", "&lol;"
    )
    + ']>\n<robot name="&lol9;"/>'
)


@pytest.mark.parametrize(
    ("text", "word"),
    [
        (XXE, "DOCTYPE"),
        (LAUGHS, "DOCTYPE"),
        ('<?xml version="1.0"?>\n<!DOCTYPE robot>\n<robot name="a"/>', "DOCTYPE"),
        ('<robot name="a"><!ENTITY x "y"></robot>', "ENTITY"),
        ('<?xml-stylesheet href="http://evil/x.xsl"?><robot name="a"/>', "xml-stylesheet"),
        (
            '<robot xmlns:xi="http://www.w3.org/2001/XInclude"><xi:include href="/etc/passwd"/></robot>',
            "XInclude",
        ),
    ],
)
def test_xml_gate_refuses_dtds_entities_and_external_content(text: str, word: str) -> None:
    with pytest.raises(UnsafeBundleError, match=word):
        check_xml(text)
    with pytest.raises(UnsafeBundleError, match=word):
        check_xml(text.encode("utf-8"))


def test_xml_gate_reports_malformed_xml_with_line() -> None:
    with pytest.raises(HandFormatError, match="line 3"):
        check_xml('<?xml version="1.0"?>\n<robot name="a">\n<link name="b">\n</robot>')
    with pytest.raises(HandFormatError, match="UTF-8"):
        check_xml(b"<robot name='\xff\xfe\xfa'/>" + b"\xc3")


def test_xml_gate_accepts_bom_and_detects_format() -> None:
    text = check_xml(b"\xef\xbb\xbf" + urdf().encode())
    assert text.startswith("<?xml")
    assert detect_format(parse_xml(text)) == "urdf"
    assert detect_format(parse_xml(mjcf())) == "mjcf"
    with pytest.raises(HandFormatError, match="<sdf>"):
        detect_format(parse_xml("<sdf/>"))


def test_file_references_lists_every_path() -> None:
    text = (
        '<mujoco><compiler meshdir="m" texturedir="t"/><asset><mesh file="a.stl"/>'
        '<texture file="t.png"/><hfield file="h.png"/><skin file="s.skn"/></asset>'
        '<include file="inc.xml"/></mujoco>'
    )
    refs = file_references(text, "mjcf")
    assert refs == [
        ("meshdir", "m"),
        ("texturedir", "t"),
        ("mesh", "a.stl"),
        ("texture", "t.png"),
        ("hfield", "h.png"),
        ("skin", "s.skn"),
        ("include", "inc.xml"),
    ]
    assert file_references(urdf("x/y.dae"), "urdf") == [("mesh", "x/y.dae")]


def test_xxe_upload_refused(tmp_path: Path, workdir: Path) -> None:
    refuse(tmp_path, workdir, XXE.encode(), "hand.urdf", UnsafeBundleError, "DOCTYPE")
    refuse(tmp_path, workdir, LAUGHS.encode(), "hand.urdf", UnsafeBundleError, "DOCTYPE")
    members = {"hand.urdf": XXE.encode()}
    refuse(tmp_path, workdir, make_zip(members), "hand.zip", UnsafeBundleError, "DOCTYPE")


# -- archive members -----------------------------------------------------------------------------------


def test_zip_slip_refused(tmp_path: Path, workdir: Path) -> None:
    members = {**good_members(), "../evil.txt": b"pwned", "../../evil.txt": b"pwned"}
    refuse(tmp_path, workdir, make_zip(members), "hand.zip", UnsafeBundleError, "..")
    refuse(tmp_path, workdir, make_tar(members), "hand.tar.gz", UnsafeBundleError, "..")
    win = {**good_members(), "..\\evil.txt": b"pwned"}
    refuse(tmp_path, workdir, make_zip(win), "hand.zip", UnsafeBundleError, "..")


def test_absolute_member_refused(tmp_path: Path, workdir: Path) -> None:
    target = tmp_path / "abs_evil.txt"
    members = {**good_members(), str(target): b"pwned"}
    refuse(tmp_path, workdir, make_zip(members), "hand.zip", UnsafeBundleError, "absolute")
    refuse(tmp_path, workdir, make_tar(members), "hand.tgz", UnsafeBundleError, "absolute")
    drive = {**good_members(), "C:/evil.txt": b"pwned"}
    refuse(tmp_path, workdir, make_zip(drive), "hand.zip", UnsafeBundleError, "absolute")
    assert not target.exists()


@pytest.mark.parametrize("kind", [tarfile.SYMTYPE, tarfile.LNKTYPE])
def test_tar_links_refused(tmp_path: Path, workdir: Path, kind: bytes) -> None:
    secret = tmp_path / "secret.stl"
    secret.write_bytes(stl_bytes())
    data = make_tar(good_members(), links={"mypkg/meshes/b.stl": (kind, str(secret))})
    refuse(tmp_path, workdir, data, "hand.tar.gz", UnsafeBundleError, "link")


@pytest.mark.parametrize("kind", [tarfile.CHRTYPE, tarfile.FIFOTYPE, tarfile.BLKTYPE])
def test_tar_devices_refused(tmp_path: Path, workdir: Path, kind: bytes) -> None:
    data = make_tar(good_members(), links={"mypkg/dev": (kind, "")})
    refuse(tmp_path, workdir, data, "hand.tar.gz", UnsafeBundleError, "regular file")


def test_zip_symlink_refused(tmp_path: Path, workdir: Path) -> None:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, data in good_members().items():
            zf.writestr(name, data)
        info = zipfile.ZipInfo("mypkg/meshes/link.stl")
        info.create_system = 3
        info.external_attr = (stat.S_IFLNK | 0o777) << 16
        zf.writestr(info, "/etc/passwd")
    refuse(tmp_path, workdir, buf.getvalue(), "hand.zip", UnsafeBundleError, "symlink")


def test_member_count_bomb_refused(tmp_path: Path, workdir: Path) -> None:
    members = {**good_members(), **{f"junk/{i}.txt": b"x" for i in range(30)}}
    limits = BundleLimits(max_files=20)
    refuse(tmp_path, workdir, make_zip(members), "hand.zip", BundleLimitError, "members", limits)
    refuse(tmp_path, workdir, make_tar(members), "hand.tar.gz", BundleLimitError, "members", limits)


def test_compression_ratio_bomb_refused(tmp_path: Path, workdir: Path) -> None:
    members = {**good_members(), "mypkg/meshes/zeros.stl": bytes(20 * MiB)}
    zdata = make_zip(members)
    assert len(zdata) < 200_000  # 20 MB of zeros packs into a few tens of kB
    refuse(tmp_path, workdir, zdata, "hand.zip", UnsafeBundleError, "compression")
    refuse(tmp_path, workdir, make_tar(members), "hand.tar.gz", UnsafeBundleError, "compression")


def test_unpacked_size_cap(tmp_path: Path, workdir: Path) -> None:
    import os as _os

    members = {**good_members(), "mypkg/meshes/noise.bin": _os.urandom(3 * MiB)}
    limits = BundleLimits(max_unpacked_bytes=2 * MiB)
    refuse(tmp_path, workdir, make_zip(members), "hand.zip", BundleLimitError, "MiB", limits)
    refuse(tmp_path, workdir, make_tar(members), "hand.tar.gz", BundleLimitError, "MiB", limits)


class _Endless:
    """A stream that never ends: what a member whose header lies about its size looks like."""

    def __init__(self) -> None:
        self.served = 0

    def read(self, size: int = -1, /) -> bytes:
        n = 64 * 1024 if size < 0 else size
        self.served += n
        return bytes(n)


def test_bytes_actually_written_are_counted_not_declared() -> None:
    limits = BundleLimits(max_unpacked_bytes=1 * MiB)
    src = _Endless()
    out = io.BytesIO()
    with pytest.raises(BundleLimitError, match="more than 1 MiB"):
        copy_capped(
            src,
            out,
            name="x",
            declared=10 * MiB,
            compressed=None,
            budget=MiB,
            limits=limits,
        )
    assert out.tell() <= MiB and src.served < 2 * MiB  # stopped at the cap, not at the end
    src = _Endless()
    with pytest.raises(UnsafeBundleError, match="larger than its header"):
        copy_capped(
            src,
            io.BytesIO(),
            name="x",
            declared=1000,
            compressed=None,
            budget=MiB,
            limits=limits,
        )
    with pytest.raises(UnsafeBundleError, match="compression"):
        copy_capped(
            _Endless(),
            io.BytesIO(),
            name="x",
            declared=10 * MiB,
            compressed=100,
            budget=20 * MiB,
            limits=limits,
        )


def test_upload_over_limit_refused_before_reading(tmp_path: Path, workdir: Path) -> None:
    limits = BundleLimits(max_upload_bytes=1 * MiB)
    refuse(tmp_path, workdir, bytes(2 * MiB), "hand.zip", BundleLimitError, "limit", limits)
    big = workdir / "big.zip"
    with big.open("wb") as fh:  # a sparse 60 MB file: refused by its size, never read
        fh.truncate(60 * MiB)
    with pytest.raises(BundleLimitError, match="50 MiB"):
        open_bundle(big, limits=BundleLimits(), workdir=workdir)
    big.unlink()


def test_two_descriptions_refused(tmp_path: Path, workdir: Path) -> None:
    members = {**good_members(), "mypkg/other.urdf": urdf(None).encode()}
    refuse(tmp_path, workdir, make_zip(members), "hand.zip", HandFormatError, "2 hand descriptions")
    members = {**good_members(), "mypkg/hand.xml": mjcf().encode()}
    refuse(tmp_path, workdir, make_zip(members), "hand.zip", HandFormatError, "exactly one")


def test_no_description_refused(tmp_path: Path, workdir: Path) -> None:
    members = {"meshes/a.stl": stl_bytes(), "package.xml": b"<package/>", "hand.xacro": b"<robot/>"}
    refuse(tmp_path, workdir, make_zip(members), "hand.zip", HandFormatError, "no hand description")


def test_unknown_extension_refused(tmp_path: Path, workdir: Path) -> None:
    refuse(tmp_path, workdir, b"Rar!\x1a\x07", "hand.rar", UnsupportedFormatError, ".rar")
    refuse(tmp_path, workdir, stl_bytes(), "a.stl", UnsupportedFormatError, ".stl")
    refuse(tmp_path, workdir, b"\x00\x01garbage", "", UnsupportedFormatError, "cannot tell")
    refuse(tmp_path, workdir, b"not a zip at all", "hand.zip", HandFormatError, "zip")


# -- mesh references -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("ref", "word"),
    [
        ("file:///etc/passwd", "file:"),
        ("/etc/passwd", "absolute"),
        ("../../secret.stl", "escapes"),
        ("meshes/../../../../secret.stl", "escapes"),
        ("http://example.com/a.stl", "http:"),
        ("https://example.com/a.stl", "https:"),
        ("C:\\meshes\\a.stl", "drive"),
        ("package://mypkg/../../secret.stl", ".."),
    ],
)
def test_hostile_mesh_paths_refused(tmp_path: Path, workdir: Path, ref: str, word: str) -> None:
    (tmp_path / "secret.stl").write_bytes(stl_bytes())  # exists, so only confinement can refuse it
    members = {"hand.urdf": urdf(ref).encode(), "meshes/a.stl": stl_bytes()}
    refuse(tmp_path, workdir, make_zip(members), "hand.zip", UnsafeBundleError, word)
    refuse(tmp_path, workdir, urdf(ref).encode(), "hand.urdf", UnsafeBundleError, word)


def test_missing_mesh_refused(tmp_path: Path, workdir: Path) -> None:
    members = {"hand.urdf": urdf("meshes/b.stl").encode(), "meshes/a.stl": stl_bytes()}
    refuse(tmp_path, workdir, make_zip(members), "hand.zip", HandFormatError, "must contain")
    refuse(tmp_path, workdir, urdf().encode(), "hand.urdf", HandFormatError, "must contain")


def test_symlink_out_of_trusted_directory_refused(tmp_path: Path) -> None:
    root = tmp_path / "pkg"
    (root / "meshes").mkdir(parents=True)
    secret = tmp_path / "secret.stl"
    secret.write_bytes(stl_bytes())
    os.symlink(secret, root / "meshes" / "a.stl")
    (root / "hand.urdf").write_text(urdf("meshes/a.stl"))
    with pytest.raises(UnsafeBundleError, match="symlink"):
        Bundle.from_directory(root, "hand.urdf")


def test_hostile_mjcf_include_refused(tmp_path: Path, workdir: Path) -> None:
    inc = '<!DOCTYPE m [<!ENTITY x SYSTEM "file:///etc/passwd">]><mujoco>&x;</mujoco>'
    members = {
        "hand.xml": mjcf(include="inc.xml").encode(),
        "inc.xml": inc.encode(),
        "meshes/a.stl": stl_bytes(),
    }
    refuse(tmp_path, workdir, make_zip(members), "hand.zip", UnsafeBundleError, "DOCTYPE")
    members = {"hand.xml": mjcf(meshdir="../..").encode(), "meshes/a.stl": stl_bytes()}
    refuse(tmp_path, workdir, make_zip(members), "hand.zip", UnsafeBundleError, "escapes")


# -- meshes --------------------------------------------------------------------------------------------


def test_oversized_mesh_refused(tmp_path: Path) -> None:
    clear_cache()
    liar = tmp_path / "liar.stl"
    liar.write_bytes(b"\x00" * 80 + struct.pack("<I", 10_000_000))  # claims 10 M faces, holds none
    with pytest.raises(MeshLimitError, match="10000000 faces"):
        load_mesh(liar, BundleLimits())
    real = tmp_path / "real.stl"
    real.write_bytes(stl_bytes())
    with pytest.raises(MeshLimitError, match=r"real\.stl has 12 faces, more than the limit of 5"):
        load_mesh(real, BundleLimits(max_mesh_faces=5))
    with pytest.raises(MeshLimitError, match="vertices"):
        load_mesh(real, BundleLimits(max_mesh_vertices=4))
    assert len(load_mesh(real, BundleLimits()).faces) == 12  # same file, larger limits: loads


def test_bad_meshes_refused(tmp_path: Path) -> None:
    clear_cache()
    (tmp_path / "empty.stl").write_bytes(b"")
    with pytest.raises(MeshLimitError, match="empty"):
        load_mesh(tmp_path / "empty.stl", BundleLimits())
    (tmp_path / "bad.ply").write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\nend_header\nnope\n")
    with pytest.raises(MeshLimitError, match=r"bad\.ply"):
        load_mesh(tmp_path / "bad.ply", BundleLimits())
    (tmp_path / "x.3ds").write_bytes(b"x")
    with pytest.raises(UnsupportedFormatError, match=r"\.3ds"):
        load_mesh(tmp_path / "x.3ds", BundleLimits())
    (tmp_path / "evil.dae").write_text('<!DOCTYPE c [<!ENTITY x SYSTEM "file:///etc/passwd">]><COLLADA/>')
    with pytest.raises(UnsafeBundleError, match="DOCTYPE"):
        load_mesh(tmp_path / "evil.dae", BundleLimits())


def test_mesh_formats_scale_and_cache(tmp_path: Path) -> None:
    clear_cache()
    box = trimesh.creation.box((1.0, 2.0, 3.0))
    for ext in ("stl", "obj", "ply", "dae"):
        box.export(tmp_path / f"box.{ext}")
        m = load_mesh(tmp_path / f"box.{ext}", BundleLimits(), scale=(0.001, 0.001, 0.001))
        assert m.faces.shape == (12, 3)
        assert m.extents == pytest.approx([0.001, 0.002, 0.003])
    a = load_mesh(tmp_path / "box.stl", BundleLimits())
    a.apply_translation([5.0, 0.0, 0.0])  # a copy: the cached mesh is not moved
    b = load_mesh(tmp_path / "box.stl", BundleLimits())
    assert b.bounds[0] == pytest.approx([-0.5, -1.0, -1.5])


# -- good bundles --------------------------------------------------------------------------------------


@pytest.mark.parametrize("ref", ["package://mypkg/meshes/a.stl", "meshes/a.stl", "a.stl", "meshes/A.STL"])
def test_good_zip_resolves_references(workdir: Path, ref: str) -> None:
    with open_bundle(make_zip(good_members(ref)), "hand.zip", workdir=workdir) as b:
        assert b.format == "urdf"
        assert b.filename == "hand.zip"
        assert b.description == b.root / "mypkg" / "hand.urdf"
        expected = b.root / "mypkg" / "meshes" / "a.stl"
        assert b.resolve(ref) == expected
        assert [r.path for r in b.references()] == [expected]
        assert len(load_mesh(expected, b.limits).faces) == 12
        root = b.root
        assert root.is_relative_to(workdir)
    assert not root.exists()  # the context manager removed the unpacked folder


def test_good_tar_gz(tmp_path: Path, workdir: Path) -> None:
    path = tmp_path / "hand.tar.gz"
    path.write_bytes(make_tar(good_members("meshes/a.stl")))
    b = open_bundle(path, workdir=workdir)
    try:
        assert b.text == urdf("meshes/a.stl")
        assert b.resolve("package://mypkg/meshes/a.stl") == b.root / "mypkg" / "meshes" / "a.stl"
    finally:
        b.cleanup()
    assert list(workdir.iterdir()) == []


def test_good_mjcf_with_mesh_and_include(workdir: Path) -> None:
    inc = '<mujoco><asset><mesh name="b" file="b.stl"/></asset></mujoco>'
    members = {
        "gripper/hand.xml": mjcf("a.stl", "meshes", include="parts/inc.xml").encode(),
        "gripper/parts/inc.xml": inc.encode(),
        "gripper/meshes/a.stl": stl_bytes(),
        "gripper/meshes/b.stl": stl_bytes(),
    }
    with open_bundle(make_zip(members), "gripper.zip", workdir=workdir) as b:
        assert b.format == "mjcf"
        assert b.description.name == "hand.xml"
        refs = {(r.kind, r.ref): r.path for r in b.references()}
        meshes = b.root / "gripper" / "meshes"
        assert refs[("mesh", "a.stl")] == meshes / "a.stl"
        assert refs[("mesh", "b.stl")] == meshes / "b.stl"
        assert refs[("include", "parts/inc.xml")] == b.root / "gripper" / "parts" / "inc.xml"
        assert refs[("meshdir", "meshes")] == meshes


def test_single_description_file(tmp_path: Path, workdir: Path) -> None:
    with open_bundle(urdf(None).encode(), "../../sneaky name.urdf", workdir=workdir) as b:
        assert b.description.parent == b.root and b.root.is_relative_to(workdir)
        assert b.description.name == "sneaky_name.urdf"
    on_disk = tmp_path / "h.xml"
    on_disk.write_text(mjcf("a.stl", meshdir=None))
    (tmp_path / "a.stl").write_bytes(stl_bytes())
    b = open_bundle(on_disk, workdir=workdir)
    assert b.format == "mjcf" and b.root == tmp_path.resolve()
    assert b.resolve("a.stl") == tmp_path.resolve() / "a.stl"


def test_from_directory_package_suffixes_and_text_override(tmp_path: Path) -> None:
    root = tmp_path / "share" / "example-robot-data"
    meshes = root / "robots" / "allegro_hand_description" / "meshes"
    meshes.mkdir(parents=True)
    (meshes / "x.STL").write_bytes(stl_bytes())
    desc = root / "robots" / "allegro_hand_description" / "urdf" / "hand.urdf"
    desc.parent.mkdir()
    ref = "package://example-robot-data/robots/allegro_hand_description/meshes/x.STL"
    desc.write_text(urdf(ref))
    b = Bundle.from_directory(root, desc)
    assert b.resolve(ref) == meshes / "x.STL"
    assert b.resolve("package://allegro_hand_description/meshes/x.stl") == meshes / "x.STL"
    assert b.resolve("../meshes/x.STL") == meshes / "x.STL"
    fixed = Bundle.from_directory(root, "robots/allegro_hand_description/urdf/hand.urdf", text=urdf("x.stl"))
    assert fixed.text == urdf("x.stl") and fixed.references()[0].path == meshes / "x.STL"
    with pytest.raises(UnsafeBundleError, match="DOCTYPE"):
        Bundle.from_directory(root, desc, text=XXE)
    with pytest.raises(UnsafeBundleError, match="escapes"):
        b.resolve("../../../../../secret.stl")
