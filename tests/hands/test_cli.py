"""The hand options on the command line: fingers, root link, contact overrides, options files, package
paths, loader warnings, and the export round trip, for `hands show/export` and `grasp plan/render`."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import trimesh
from typer.testing import CliRunner

from unigrasp.cli import app
from unigrasp.clouds.io import write_cloud
from unigrasp.hands.sources.catalog import MissingPackageError, load_catalog_hand
from unigrasp.hands.sources.procedural import generate_gripper, sample_spec

LINK = '<link name="{n}"><collision><geometry>{g}</geometry></collision></link>'
JOINT = """<joint name="{j}" type="revolute"><parent link="palm"/><child link="{n}"/><origin xyz="{x} 0 0.02"/>
<axis xyz="0 1 0"/><limit lower="0" upper="1" effort="1" velocity="1"/>{mimic}</joint>"""


def _urdf(geometry: str, mimic: str = "") -> str:
    box = '<box size="0.04 0.04 0.02"/>'
    return ('<robot name="r">' + LINK.format(n="palm", g=box)
            + LINK.format(n="f0", g=geometry) + JOINT.format(j="acme_j0", n="f0", x=0.02, mimic="")
            + LINK.format(n="f1", g=geometry) + JOINT.format(j="acme_j1", n="f1", x=-0.02, mimic=mimic)
            + "</robot>")


def _show(*args: str, env: dict[str, str] | None = None) -> dict:  # type: ignore[type-arg]
    r = CliRunner().invoke(app, ["hands", "show", *args, "--json"], env=env)
    assert r.exit_code == 0, r.output
    return json.loads(r.output)  # type: ignore[no-any-return]


def test_show_reports_loader_warnings(tmp_path: Path) -> None:
    path = tmp_path / "r.urdf"
    path.write_text(_urdf('<box size="0.01 0.01 0.04"/>', '<mimic joint="j0"/>'))
    info = _show(str(path))
    assert info["dof"] == 1
    assert len(info["warnings"]) == 1 and "'acme_j0'" in info["warnings"][0]
    r = CliRunner().invoke(app, ["hands", "show", str(path)])
    assert "warning: the mimic tag of joint acme_j1" in r.output


def test_contact_override_and_fingers_on_a_file(tmp_path: Path) -> None:
    path = tmp_path / "r.urdf"
    path.write_text(_urdf('<box size="0.01 0.01 0.04"/>'))
    info = _show(str(path), "--fingers", "f1,f0", "--contact", "f0=0.001,0,0.01,1,0,0")
    assert [f["tip_link"] for f in info["fingers"]] == ["f1", "f0"]
    assert info["fingers"][1]["contact_offset"] == [0.001, 0.0, 0.01]
    assert info["fingers"][1]["contact_normal"] == [1.0, 0.0, 0.0]
    r = CliRunner().invoke(app, ["hands", "show", str(path), "--contact", "f0=1,2"])
    assert r.exit_code == 2 and "LINK=ox,oy,oz,nx,ny,nz" in r.output


def test_package_path_flag_and_environment(tmp_path: Path) -> None:
    path = tmp_path / "upload" / "r.urdf"
    path.parent.mkdir()
    path.write_text(_urdf('<mesh filename="package://acme_hand/meshes/tip.stl"/>'))
    pkg = tmp_path / "ws" / "acme_hand"
    (pkg / "meshes").mkdir(parents=True)
    trimesh.creation.box(extents=(0.01, 0.01, 0.03)).export(pkg / "meshes" / "tip.stl")
    r = CliRunner().invoke(app, ["hands", "show", str(path)])
    assert r.exit_code == 2 and "not in the bundle" in r.output
    assert _show(str(path), "--package-path", str(tmp_path / "ws"))["n_fingers"] == 2
    env = {"UNIGRASP_PACKAGE_PATH": os.pathsep.join(["/nonexistent", str(tmp_path / "ws")])}
    assert _show(str(path), env=env)["n_fingers"] == 2


def test_export_then_show_with_the_options_file(tmp_path: Path) -> None:
    try:
        hand = load_catalog_hand("robotiq-2f-85")
    except MissingPackageError as e:
        pytest.skip(str(e))
    out = tmp_path / "r85.zip"
    r = CliRunner().invoke(app, ["hands", "export", "robotiq-2f-85", "-o", str(out)])
    assert r.exit_code == 0, r.output
    info = _show(str(out), "--options", str(tmp_path / "r85.options.json"))
    assert info["name"] == "robotiq-2f-85" and info["dof"] == 1
    assert [f["tip_link"] for f in info["fingers"]] == [f.tip_link for f in hand.fingers]
    for k, f in enumerate(info["fingers"]):
        assert f["contact_offset"] == pytest.approx(hand.tip_offsets[k], abs=1e-5)
    mimics = {j["name"]: j["mimic"]["joint"] for j in info["joints"] if j["mimic"]}
    assert mimics == {j.name: j.mimic[0] for j in hand.joints if j.mimic}


def test_grasp_plan_and_render_take_the_hand_options(tmp_path: Path) -> None:
    """Named fingers choose the contact fingers and their order: a parallel-jaw gripper planned with its
    fingers named in reverse order gives grasps whose contacts come in that order. (A 3-finger radial
    gripper with two of its fingers named cannot grasp at all: its pads are 120 degrees apart, never
    antipodal within the friction cone, which the exact collision and IK now find.)"""
    seed = next(i for i in range(100) if sample_spec(i).n_fingers == 2 and sample_spec(i).n_independent == 1)
    name, text = generate_gripper(seed)
    urdf = tmp_path / f"{name}.urdf"
    urdf.write_text(text)
    mesh = trimesh.creation.box(extents=(0.04, 0.04, 0.04))
    pts, face = trimesh.sample.sample_surface_even(mesh, 1024, seed=0)
    cloud = tmp_path / "box.ply"
    write_cloud(cloud, np.asarray(pts) + np.array([0.0, 0.0, 0.1]), mesh.face_normals[face])
    out = tmp_path / "g.json"
    r = CliRunner().invoke(app, ["grasp", "plan", str(urdf), str(cloud), "--top-k", "1", "--timeout", "20",
                                 "--fingers", "finger1_tip,finger0_tip", "-o", str(out)])
    assert r.exit_code == 0, r.output
    grasps = json.loads(out.read_text())["grasps"]
    assert grasps and all([c["finger"] for c in g["contacts"]] == ["finger1_tip", "finger0_tip"] for g in grasps)
    png = tmp_path / "g.png"
    r = CliRunner().invoke(app, ["grasp", "render", str(urdf), str(cloud), "--grasps", str(out), "-o", str(png),
                                 "--fingers", "finger1_tip,finger0_tip"])
    assert r.exit_code == 0, r.output
    assert png.stat().st_size > 1000
