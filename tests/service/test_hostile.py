"""Hostile and broken uploads over HTTP: every one gets a 4xx problem that says what to fix, and the store
is exactly as it was (same hands listed, same count in /metrics)."""

from __future__ import annotations

import io
import stat
import tarfile
import zipfile
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from servers import Server

MiB = 1024 * 1024
BOX_URDF = """<?xml version="1.0"?>
<robot name="jaw">
  <link name="palm"><collision><geometry><box size="0.08 0.04 0.02"/></geometry></collision></link>
  <link name="left"><collision><geometry>{left}</geometry></collision></link>
  <link name="right"><collision><geometry><box size="0.01 0.02 0.05"/></geometry></collision></link>
  <joint name="jl" type="prismatic"><parent link="palm"/><child link="left"/><origin xyz="-0.03 0 0.035"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="0.03" effort="1" velocity="1"/></joint>
  <joint name="jr" type="prismatic"><parent link="palm"/><child link="right"/><origin xyz="0.03 0 0.035"/>
    <axis xyz="-1 0 0"/><limit lower="0" upper="0.03" effort="1" velocity="1"/></joint>
</robot>
"""
GOOD = BOX_URDF.format(left='<box size="0.01 0.02 0.05"/>')


def urdf_with_mesh(ref: str) -> str:
    return BOX_URDF.format(left=f'<mesh filename="{ref}"/>')


def _zip(members: dict[str, bytes], links: dict[str, str] | None = None) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in members.items():
            z.writestr(name, data)
        for name, target in (links or {}).items():
            info = zipfile.ZipInfo(name)
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
            z.writestr(info, target)
    return buf.getvalue()


def _tar_with_link(kind: bytes) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as t:
        data = urdf_with_mesh("a.stl").encode()
        info = tarfile.TarInfo("hand.urdf")
        info.size = len(data)
        t.addfile(info, io.BytesIO(data))
        link = tarfile.TarInfo("a.stl")
        link.type = kind
        link.linkname = "/etc/passwd"
        t.addfile(link)
    return buf.getvalue()


XXE = ('<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
       '<robot name="x"><link name="&x;"/></robot>')
BILLION = '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaa"><!ENTITY b "&a;&a;&a;&a;">]><robot name="&b;"/>'

#: (case, filename, bytes, status, a word the detail must contain)
CASES = [
    ("xxe", "hand.urdf", XXE.encode(), 400, "DOCTYPE"),
    ("entity expansion", "hand.urdf", BILLION.encode(), 400, "DOCTYPE"),
    ("not xml", "hand.urdf", b"<robot name='x'><link", 400, "XML"),
    ("zip slip", "h.zip", _zip({"hand.urdf": urdf_with_mesh("../evil.stl").encode(), "../evil.stl": b"x"}), 400, ".."),
    ("absolute member", "h.zip", _zip({"hand.urdf": GOOD.encode(), "/etc/evil": b"x"}), 400, "absolute"),
    ("zip symlink", "h.zip", _zip({"hand.urdf": urdf_with_mesh("a.stl").encode()}, {"a.stl": "/etc/passwd"}), 400,
     "link"),
    ("tar symlink", "h.tar.gz", _tar_with_link(tarfile.SYMTYPE), 400, "link"),
    ("tar hard link", "h.tar.gz", _tar_with_link(tarfile.LNKTYPE), 400, "link"),
    ("too many files", "h.zip", _zip({"hand.urdf": GOOD.encode(), **{f"f{i}.txt": b"x" for i in range(40)}}), 413,
     "members"),
    ("ratio bomb", "h.zip", _zip({"hand.urdf": GOOD.encode(), "pad.bin": b"\0" * (3 * MiB // 2)}), 400, "ratio"),
    ("unpacks too large", "h.zip", _zip({"hand.urdf": GOOD.encode(), "pad.bin": b"\0" * (3 * MiB)}), 413,
     "unpacked"),
    ("mesh outside bundle", "hand.urdf", urdf_with_mesh("file:///etc/passwd").encode(), 400, "file"),
    ("missing mesh", "h.zip", _zip({"hand.urdf": urdf_with_mesh("meshes/nope.stl").encode()}), 400, "nope.stl"),
    ("two descriptions", "h.zip", _zip({"a.urdf": GOOD.encode(), "b.urdf": GOOD.encode()}), 400, "exactly one"),
    ("no description", "h.zip", _zip({"readme.txt": b"hello"}), 400, "description"),
    ("unknown type", "hand.stl", b"solid x\nendsolid x\n", 415, ".stl"),
    ("no fingers", "hand.urdf", b'<?xml version="1.0"?><robot name="r"><link name="a"/></robot>', 400, "geometry"),
]


@pytest.fixture(scope="module")
def hostile(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    d = tmp_path_factory.mktemp("hostile")
    s = Server({"UNIGRASP_DATA_DIR": str(d / "data"), "UNIGRASP_MAX_UPLOAD_MB": "1",
                "UNIGRASP_MAX_ARCHIVE_FILES": "20", "UNIGRASP_MAX_UNPACKED_MB": "2"}, d / "server.log")
    yield s
    s.stop()


def _state(c: httpx.Client) -> tuple[list[str], str]:
    hands = sorted(h["id"] for h in c.get("/v1/hands").json()["hands"])
    count = next(line for line in c.get("/metrics").text.splitlines() if line.startswith("unigrasp_hands_registered"))
    return hands, count


def test_store_has_one_good_hand_first(hostile: Server) -> None:
    with httpx.Client(base_url=hostile.url) as c:
        r = c.post("/v1/hands", files={"file": ("jaw.urdf", GOOD.encode())})
        assert r.status_code in (200, 201), r.text
        assert _state(c)[0] == [r.json()["id"]]


@pytest.mark.parametrize(("case", "filename", "data", "status", "word"), CASES, ids=[c[0] for c in CASES])
def test_hostile_upload_refused_and_nothing_changes(hostile: Server, case: str, filename: str, data: bytes,
                                                    status: int, word: str) -> None:
    with httpx.Client(base_url=hostile.url) as c:
        before = _state(c)
        r = c.post("/v1/hands", files={"file": (filename, data)})
        assert r.status_code == status, (case, r.text)
        assert r.headers["content-type"] == "application/problem+json"
        body = r.json()
        assert body["status"] == status and word.lower() in body["detail"].lower(), body
        assert _state(c) == before


def test_over_size_bodies_with_and_without_content_length(hostile: Server) -> None:
    big = b"<robot>" + b" " * (2 * MiB) + b"</robot>"
    with httpx.Client(base_url=hostile.url) as c:
        before = _state(c)
        r = c.post("/v1/hands", files={"file": ("big.urdf", big)})  # httpx sends Content-Length
        assert r.status_code == 413 and "limit" in r.json()["detail"]

        def chunks() -> Iterator[bytes]:  # no Content-Length: Transfer-Encoding chunked
            boundary = b"--x\r\nContent-Disposition: form-data; name=\"file\"; filename=\"big.urdf\"\r\n\r\n"
            yield boundary
            for _ in range(32):
                yield b" " * 65536
            yield b"\r\n--x--\r\n"

        r = c.post("/v1/hands", content=chunks(), headers={"content-type": "multipart/form-data; boundary=x"})
        assert r.status_code == 413, r.text
        assert "content-length" not in {k.lower() for k in r.request.headers}
        cloud = {"points": [[0.0, 0.0, 0.0]] * 900_000}  # 12.6 MB of JSON, over the grasp body cap
        hid = before[0][0]
        r = c.post(f"/v1/hands/{hid}/grasps", json=cloud)
        assert r.status_code == 413
        assert _state(c) == before


@pytest.mark.parametrize(("files", "data", "status", "word"), [
    ({"file": ("jaw.urdf", GOOD.encode())}, {"options": "{not json"}, 422, "options"),
    ({"file": ("jaw.urdf", GOOD.encode())}, {"options": '{"fingerz": ["left"]}'}, 422, "fingerz"),
    ({"file": ("jaw.urdf", GOOD.encode())}, {"options": '{"fingers": ["left", "nope"]}'}, 400, "nope"),
    ({"file": ("jaw.urdf", GOOD.encode())}, {"options": '{"root_link": "nope"}'}, 400, "root_link"),
    ({"file": ("jaw.urdf", GOOD.encode())}, {"extra": "1"}, 400, "extra"),
    ({"other": ("jaw.urdf", GOOD.encode())}, {}, 400, "file"),
])
def test_bad_registration_forms(hostile: Server, files: dict[str, tuple[str, bytes]], data: dict[str, str],
                                status: int, word: str) -> None:
    with httpx.Client(base_url=hostile.url) as c:
        before = _state(c)
        r = c.post("/v1/hands", files=files, data=data)
        assert r.status_code == status, r.text
        assert word in r.json()["detail"]
        r = c.post("/v1/hands", json={"file": GOOD})
        assert r.status_code == 415 and "multipart" in r.json()["detail"]
        assert _state(c) == before


def test_upload_folder_is_left_clean(hostile: Server, tmp_path: Path) -> None:
    uploads = Path(hostile.log).parent / "data" / "uploads"
    mine = list(uploads.iterdir())  # one folder per server process, empty between requests
    assert len(mine) == 1 and mine[0].is_dir() and list(mine[0].iterdir()) == []
