"""Where files are found: MJCF compiler folders as MuJoCo reads them, description paths relative to any
working directory, and ``package://`` through a search path (the CLI's) that uploads never get."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np
import pytest
import trimesh

from unigrasp.errors import HandFormatError, UnsafeBundleError
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.sources.packages import package_resolver, split_search_path
from unigrasp.hands.upload.bundle import open_bundle

mujoco = pytest.importorskip("mujoco")

BODY = """<worldbody><body name="palm"><geom type="box" size="0.02 0.02 0.01"/>
<body name="f1" pos="0.02 0 0.02"><joint name="j1" type="hinge" axis="0 1 0" range="0 1"/>
<geom type="mesh" mesh="tip"/></body>
<body name="f2" pos="-0.02 0 0.02"><joint name="j2" type="hinge" axis="0 1 0" range="-1 0"/>
<geom type="mesh" mesh="tip"/></body></body></worldbody>"""


def _stl(path: Path, length: float) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    trimesh.creation.box(extents=(0.01, 0.01, length)).export(path)


def _mjcf(compiler: str, mesh_file: str = "tip.stl") -> str:
    return f'<mujoco>{compiler}<asset><mesh name="tip" file="{mesh_file}"/></asset>{BODY}</mujoco>'


#: name -> (main file, its text, {mesh file: box length}); the length MuJoCo reads is the one we must read.
CASES = {
    "dot": ("hand.xml", _mjcf('<compiler meshdir="./"/>'), {"tip.stl": 0.03}),
    "dot-no-slash": ("hand.xml", _mjcf('<compiler meshdir="."/>'), {"tip.stl": 0.03}),
    "nested": ("hand.xml", _mjcf('<compiler meshdir="assets/meshes/"/>'),
               {"assets/meshes/tip.stl": 0.03, "tip.stl": 0.05}),
    "assetdir": ("hand.xml", _mjcf('<compiler assetdir="./assets"/>'), {"assets/tip.stl": 0.03, "tip.stl": 0.05}),
    "meshdir-over-assetdir": ("hand.xml", _mjcf('<compiler assetdir="assets" meshdir="m"/>'),
                              {"m/tip.stl": 0.03, "assets/tip.stl": 0.05}),
    "subfolder-in-file": ("hand.xml", _mjcf('<compiler meshdir="./meshes"/>', "parts/tip.stl"),
                          {"meshes/parts/tip.stl": 0.03}),
    "later-compiler-wins": ("hand.xml", _mjcf('<compiler meshdir="a"/><compiler meshdir="b/"/>'),
                            {"b/tip.stl": 0.03, "a/tip.stl": 0.05}),
    "model-in-subfolder": ("models/hand.xml", _mjcf('<compiler meshdir="../meshes"/>'), {"meshes/tip.stl": 0.03}),
    "strippath": ("hand.xml", _mjcf('<compiler strippath="true" meshdir="m"/>', "some/where/tip.stl"),
                  {"m/tip.stl": 0.03, "m/some/where/tip.stl": 0.05}),
}


def _write(root: Path, main: str, text: str, meshes: dict[str, float]) -> Path:
    (root / main).parent.mkdir(parents=True, exist_ok=True)
    (root / main).write_text(text)
    for rel, length in meshes.items():
        _stl(root / rel, length)
    return root / main


def _zip(root: Path) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for p in sorted(root.rglob("*")):
            if p.is_file():
                zf.write(p, p.relative_to(root).as_posix())
    return buf.getvalue()


@pytest.mark.parametrize("case", list(CASES))
def test_mjcf_compiler_folders_as_mujoco_reads_them(case: str, tmp_path: Path) -> None:
    main, text, meshes = CASES[case]
    path = _write(tmp_path, main, text, meshes)
    ref = mujoco.MjModel.from_xml_path(str(path))  # MuJoCo reading from disk is the reference
    mj_len = float(np.ptp(ref.mesh_vert[:, 2]))
    assert mj_len == pytest.approx(0.03, abs=1e-6)
    hand = load_hand(_zip(tmp_path), filename="hand.zip")  # an upload: confined to the zip
    assert hand.n_fingers == 2
    assert float(np.ptp(hand.link_meshes["f1"].vertices[:, 2])) == pytest.approx(mj_len, abs=1e-6)
    if not main.startswith("models/"):  # a file on disk: its folder is the bundle
        assert float(np.ptp(load_hand(path).link_meshes["f2"].vertices[:, 2])) == pytest.approx(mj_len, abs=1e-6)


def test_meshdir_escaping_the_bundle_is_refused(tmp_path: Path) -> None:
    path = _write(tmp_path / "b", "hand.xml", _mjcf('<compiler meshdir="../"/>'), {})
    _stl(tmp_path / "tip.stl", 0.03)  # exists, but outside the bundle
    with pytest.raises(UnsafeBundleError, match="escapes"):
        load_hand(path)


def test_empty_file_reference_still_names_no_file(tmp_path: Path) -> None:
    path = _write(tmp_path, "hand.xml", _mjcf("", mesh_file="./"), {})
    with pytest.raises(HandFormatError, match="names no file"):
        load_hand(path)


URDF = """<robot name="r"><link name="palm"><collision><geometry><box size="0.04 0.04 0.02"/></geometry></collision>
</link>{links}</robot>"""
FINGER = """<link name="{n}"><collision><geometry><mesh filename="{ref}"/></geometry></collision></link>
<joint name="j_{n}" type="revolute"><parent link="palm"/><child link="{n}"/><origin xyz="{x} 0 0.02"/>
<axis xyz="0 1 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>"""


def _urdf(ref: str) -> str:
    return URDF.format(links=FINGER.format(n="f1", ref=ref, x=0.02) + FINGER.format(n="f2", ref=ref, x=-0.02))


@pytest.mark.parametrize("main", ["hands/x/x.urdf", "x.urdf", "a/b/c/x.xml"])
def test_relative_description_paths_from_another_working_directory(
        main: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    text = _urdf("meshes/tip.stl") if main.endswith(".urdf") else _mjcf('<compiler meshdir="meshes"/>')
    _write(tmp_path, main, text, {str(Path(main).parent / "meshes" / "tip.stl"): 0.03})
    monkeypatch.chdir(tmp_path)
    hand = load_hand(main)
    assert float(np.ptp(hand.link_meshes["f1"].vertices[:, 2])) == pytest.approx(0.03, abs=1e-6)
    monkeypatch.chdir(tmp_path / Path(main).parent)  # from the description's own folder, too
    assert load_hand(Path(main).name).n_fingers == 2


def _ros_workspace(tmp_path: Path) -> tuple[Path, Path]:
    """A URDF naming package://my_hand/... and a workspace src/group/my_hand holding the meshes."""
    urdf = tmp_path / "upload" / "hand.urdf"
    urdf.parent.mkdir(parents=True)
    urdf.write_text(_urdf("package://my_hand/meshes/tip.stl"))
    pkg = tmp_path / "ws" / "src" / "group" / "hand_pkg"  # the folder name differs from the package name
    pkg.mkdir(parents=True)
    (pkg / "package.xml").write_text("<package><name>my_hand</name></package>")
    _stl(pkg / "meshes" / "tip.stl", 0.03)
    return urdf, tmp_path / "ws" / "src"


def test_package_references_through_a_search_path(tmp_path: Path) -> None:
    urdf, src = _ros_workspace(tmp_path)
    with pytest.raises(HandFormatError, match="not in the bundle"):  # what the service does: no resolver
        load_hand(urdf)
    resolver = package_resolver(split_search_path(f"/nonexistent{__import__('os').pathsep}{src}"))
    with open_bundle(urdf, package_resolver=resolver) as bundle:
        hand = load_hand(bundle)
    assert float(np.ptp(hand.link_meshes["f1"].vertices[:, 2])) == pytest.approx(0.03, abs=1e-6)


def test_package_in_the_bundle_wins_over_the_search_path(tmp_path: Path) -> None:
    urdf, src = _ros_workspace(tmp_path)
    _stl(urdf.parent / "meshes" / "tip.stl", 0.05)  # the bundle's own copy
    with open_bundle(urdf, package_resolver=package_resolver([src])) as bundle:
        hand = load_hand(bundle)
    assert float(np.ptp(hand.link_meshes["f1"].vertices[:, 2])) == pytest.approx(0.05, abs=1e-6)


def test_uploaded_archives_ignore_installed_packages(tmp_path: Path) -> None:
    """An upload naming an installed package (here numpy's folder) cannot read it: no resolver."""
    text = _urdf("package://numpy/__init__.py")
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("hand.urdf", text)
    with pytest.raises(HandFormatError, match="not in the bundle"):
        load_hand(buf.getvalue(), filename="hand.zip")
    assert package_resolver([], installed=True)("numpy") is not None  # the CLI would find it


def test_symlink_out_of_a_package_is_refused(tmp_path: Path) -> None:
    urdf, src = _ros_workspace(tmp_path)
    target = tmp_path / "secret.stl"
    _stl(target, 0.03)
    tip = src / "group" / "hand_pkg" / "meshes" / "tip.stl"
    tip.unlink()
    tip.symlink_to(target)
    with pytest.raises(UnsafeBundleError, match="outside package"):
        open_bundle(urdf, package_resolver=package_resolver([src]))
