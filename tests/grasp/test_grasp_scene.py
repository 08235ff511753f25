"""Pictures and 3-D scenes of grasps: every grasp drawn (a grid past four), the hand as meshes posed by FK,
and a GLB scene that loads back with the hand at each grasp, the cloud and the contacts."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh
from boxes import box_on_table
from matplotlib.image import imread
from scipy.spatial import cKDTree
from typer.testing import CliRunner

from unigrasp.cli import app
from unigrasp.clouds.io import write_cloud
from unigrasp.grasp.baseline import plan_baseline
from unigrasp.grasp.render import DRAW_FACES_PER_LINK, draw_triangles, posed_triangles, render_grasps, write_glb
from unigrasp.grasp.response import Grasp
from unigrasp.hands.model.hand import Hand
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.sources.catalog import load_catalog_hand
from unigrasp.hands.sources.procedural import generate_gripper, sample_spec

TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)


def _box() -> tuple[np.ndarray, np.ndarray]:
    return box_on_table((0.05, 0.04, 0.08), 1024)


@pytest.fixture(scope="module")
def panda_grasps() -> tuple[Hand, np.ndarray, np.ndarray, list[Grasp]]:
    hand = load_catalog_hand("panda-hand")
    pts, nrm = _box()
    res = plan_baseline(hand, pts, nrm, top_k=6, support_plane=TABLE, timeout_s=20.0, max_candidates=2000)
    assert len(res.grasps) == 6
    return hand, pts, nrm, res.grasps


@pytest.fixture(scope="module")
def gripper_grasps() -> tuple[Hand, np.ndarray, np.ndarray, list[Grasp]]:
    seed = next(i for i in range(100) if sample_spec(i).n_fingers == 2 and sample_spec(i).n_independent == 1)
    name, text = generate_gripper(seed)
    hand = load_hand(text.encode(), filename=f"{name}.urdf")
    mesh = trimesh.creation.box(extents=(0.04, 0.04, 0.04))
    pts, face = trimesh.sample.sample_surface_even(mesh, 1024, seed=0)
    pts, nrm = np.asarray(pts) + np.array([0.0, 0.0, 0.1]), mesh.face_normals[face]
    res = plan_baseline(hand, pts, nrm, top_k=2, timeout_s=20.0, max_candidates=2000)
    assert res.grasps
    return hand, pts, nrm, res.grasps


def _size(png: Path) -> tuple[int, int]:
    h, w = imread(str(png)).shape[:2]
    return w, h


def test_render_draws_every_grasp_in_a_grid(tmp_path: Path, panda_grasps) -> None:  # type: ignore[no-untyped-def]
    """Five grasps: four to a row by default (two rows of two views), or all in one row; a grasp without
    IK is drawn with its contacts only."""
    hand, pts, nrm, grasps = panda_grasps
    unposed = Grasp(grasps[0].indices, None, None, None, grasps[0].quality, grasps[0].score, None)
    many = [*grasps[:4], unposed]  # 5
    panel = 4.5 * 70  # inches per panel x dpi
    out = render_grasps(hand, pts, nrm, many, tmp_path / "grid.png")
    assert _size(out) == (round(4 * panel), round(2 * 2 * panel))
    out = render_grasps(hand, pts, nrm, many, tmp_path / "row.png", columns=5)
    assert _size(out) == (round(5 * panel), round(2 * panel))


def test_drawn_meshes_are_the_links_at_their_fk_pose(panda_grasps, gripper_grasps) -> None:  # type: ignore[no-untyped-def]
    for hand, _, _, grasps in (panda_grasps, gripper_grasps):
        tris, owner = draw_triangles(hand)
        assert len(tris) and len(tris) <= DRAW_FACES_PER_LINK * len(hand.link_meshes) + 8 * len(hand.link_meshes)
        world = posed_triangles(hand, grasps, tris, owner)
        for g, w in zip(grasps, world, strict=True):
            assert g.R is not None and g.t is not None
            posed = hand.meshes_at(g.x)
            for name in hand.link_meshes:
                mine = w[owner == hand.tree.link_index(name)].reshape(-1, 3)
                ref = trimesh.Trimesh(posed[name].vertices @ g.R.T + g.t, posed[name].faces)
                if len(posed[name].faces) <= DRAW_FACES_PER_LINK:  # drawn as it is
                    assert np.allclose(np.sort(mine, axis=0), np.sort(ref.triangles.reshape(-1, 3), axis=0))
                else:  # decimated: still on the link, where FK puts it
                    assert np.allclose(mine.mean(0), ref.vertices.mean(0), atol=0.01)


def _check_scene(path: Path, hand: Hand, pts: np.ndarray, grasps: list[Grasp]) -> None:
    scene = trimesh.load(path)
    assert isinstance(scene, trimesh.Scene)
    cloud = scene.geometry["cloud"]
    assert isinstance(cloud, trimesh.PointCloud) and np.allclose(cloud.vertices, pts)
    for i, g in enumerate(grasps, start=1):
        assert g.R is not None and g.t is not None and g.x is not None
        Rl, pl = hand.link_poses(g.x)
        posed = hand.meshes_at(g.x)
        for name in hand.link_meshes:
            T, geom = scene.graph.get(f"grasp{i}_{name}")
            li = hand.tree.link_index(name)
            assert np.allclose(T[:3, :3], g.R @ Rl[0, li], atol=1e-6)
            assert np.allclose(T[:3, 3], g.R @ pl[0, li] + g.t, atol=1e-6)
            mine = trimesh.transform_points(scene.geometry[geom].vertices, T)
            expected = posed[name].vertices @ g.R.T + g.t
            assert cKDTree(expected).query(mine)[0].max() < 1e-6  # the mesh at the grasp pose, as FK puts it
            assert cKDTree(mine).query(expected)[0].max() < 1e-6
        for f, idx in zip(hand.fingers, g.indices, strict=True):
            T, geom = scene.graph.get(f"grasp{i}_contact_{f.name}")
            assert np.allclose(T[:3, 3], pts[idx]) and geom is not None
        assert f"grasp{i}_normals" in scene.graph.nodes_geometry


def test_glb_round_trip(tmp_path: Path, panda_grasps, gripper_grasps) -> None:  # type: ignore[no-untyped-def]
    for hand, pts, nrm, grasps in (panda_grasps, gripper_grasps):
        path = write_glb(hand, pts, nrm, grasps, tmp_path / f"{hand.name}.glb")
        _check_scene(path, hand, pts, grasps)


def test_render_command_writes_png_and_glb(tmp_path: Path, panda_grasps) -> None:  # type: ignore[no-untyped-def]
    """`grasp render` from a plan's JSON: -o x.glb writes only the scene, --glb adds it to the picture."""
    hand, pts, nrm, _ = panda_grasps
    cloud = tmp_path / "box.ply"
    write_cloud(cloud, pts, nrm)
    plan = tmp_path / "g.json"
    r = CliRunner().invoke(app, ["grasp", "plan", "panda-hand", str(cloud), "--top-k", "5",
                                 "--support-plane", "0,0,1,0", "-o", str(plan)])
    assert r.exit_code == 0, r.output
    assert "stages: " in r.output and "hint" not in r.output
    r = CliRunner().invoke(app, ["grasp", "render", "panda-hand", str(cloud), "--grasps", str(plan),
                                 "-o", str(tmp_path / "only.glb")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "only.glb").exists() and not list(tmp_path.glob("*.png"))
    r = CliRunner().invoke(app, ["grasp", "render", "panda-hand", str(cloud), "--grasps", str(plan),
                                 "-o", str(tmp_path / "g.png"), "--glb", str(tmp_path / "g.glb"), "--columns", "5"])
    assert r.exit_code == 0, r.output
    assert _size(tmp_path / "g.png") == (round(5 * 4.5 * 70), round(2 * 4.5 * 70))
    from unigrasp.grasp.response import pose_from_json

    body = json.loads(plan.read_text())
    grasps = []
    for g in body["grasps"]:
        R, t = pose_from_json(g["hand_pose"])
        x = np.array([g["joint_positions"][j] for j in hand.tree.independent])
        grasps.append(Grasp(np.array([c["index"] for c in g["contacts"]]), R, t, x, g["quality"], g["score"], 0.0))
    _check_scene(tmp_path / "g.glb", hand, pts, grasps)
