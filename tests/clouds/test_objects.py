"""Objects: random_urdfs load (168 refused), 5 scales of 5 to 25 cm, stable on the table; procedural shapes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from unigrasp.clouds.objects import (
    ObjectDefectError,
    is_stable,
    iter_instances,
    mesh_defect,
    object_instance,
    object_instances,
    procedural_ids,
    rest_pose,
    source_mesh,
)
from unigrasp.clouds.objects.procedural import KINDS, make_procedural, parse_procedural_id
from unigrasp.constants import OBJECT_SCALES_M

pytest.importorskip("pybullet_data")

SAMPLE = ["bullet_000", "bullet_001", "bullet_042", "bullet_333", "bullet_777", "bullet_999"]
PROC_SAMPLE = [f"proc_{kind}_0003" for kind in KINDS]


@pytest.mark.parametrize("object_id", SAMPLE + PROC_SAMPLE)
def test_instances_span_the_scales_and_rest_stably(object_id: str) -> None:
    instances = object_instances(object_id)
    assert [i.scale_index for i in instances] == list(range(5))
    sides = [i.longest_side for i in instances]
    np.testing.assert_allclose(sides, OBJECT_SCALES_M, rtol=1e-9)
    assert min(sides) == pytest.approx(0.05) and max(sides) == pytest.approx(0.25)
    pose = rest_pose(object_id)
    assert pose.probability > 0
    for inst in instances:
        lo = inst.mesh.bounds[0]
        assert abs(lo[2]) < 1e-12  # resting on z = 0
        np.testing.assert_allclose(inst.center_mass[:2], 0.0, atol=1e-12)  # centre of mass above the origin
        assert is_stable(inst.mesh, inst.center_mass)
        assert np.isfinite(inst.mesh.vertices).all()
    # Scaling is uniform: every instance is the same shape.
    a, b = instances[0], instances[4]
    np.testing.assert_allclose(a.mesh.vertices * (b.scale / a.scale), b.mesh.vertices, atol=1e-12)


def test_bullet_168_is_refused_with_the_reason() -> None:
    with pytest.raises(ObjectDefectError, match=r"bullet_168: .*NaN"):
        source_mesh("bullet_168")


def test_paper_thin_object_is_refused() -> None:
    with pytest.raises(ObjectDefectError, match=r"bullet_295: too thin: 0\.9 mm tall"):
        rest_pose("bullet_295")


def test_mesh_defects_are_detected_generically() -> None:
    box = trimesh.creation.box()
    assert mesh_defect(box) is None
    assert "empty" in str(mesh_defect(trimesh.Trimesh()))
    nan = box.copy()
    nan.vertices[3] = np.nan
    assert "1 of 8 vertices are NaN" in str(mesh_defect(nan))
    flat = trimesh.Trimesh(np.c_[np.random.default_rng(0).random((20, 2)), np.zeros(20)], [[0, 1, 2], [3, 4, 5]])
    assert "degenerate" in str(mesh_defect(flat))
    bad_index = trimesh.Trimesh(box.vertices, np.vstack([box.faces, [[0, 1, 99]]]), process=False)
    assert "outside" in str(mesh_defect(bad_index))
    inverted = box.copy()
    inverted.invert()
    assert "inside out" in str(mesh_defect(inverted))


def test_unstable_pose_is_caught() -> None:
    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    box.apply_translation([0, 0, 0.05])
    assert is_stable(box, np.array([0, 0, 0.05]))
    assert not is_stable(box, np.array([0.06, 0, 0.05]))  # centre of mass outside the footprint
    tilted = box.copy()
    tilted.apply_transform(trimesh.transformations.rotation_matrix(0.3, [1, 0, 0]))
    tilted.apply_translation([0, 0, -tilted.bounds[0, 2]])
    assert not is_stable(tilted, tilted.center_mass)  # standing on an edge


def test_procedural_shapes_are_closed_seeded_and_distinct() -> None:
    ids = procedural_ids()
    assert len(ids) == len(set(ids)) == 240 and ids[7] == "proc_box_0007"
    for object_id in PROC_SAMPLE:
        a, b = make_procedural(object_id), make_procedural(object_id)
        np.testing.assert_array_equal(a.vertices, b.vertices)
        assert a.is_watertight and a.volume > 0
        other = make_procedural(object_id.replace("0003", "0004"))
        assert not np.allclose(np.sort(a.extents), np.sort(other.extents))
    assert parse_procedural_id("proc_superquadric_0012") == ("superquadric", 12)
    with pytest.raises(ValueError, match="not a procedural object id"):
        parse_procedural_id("proc_teapot_0001")


def test_instance_fields_and_cloud() -> None:
    inst = object_instance("bullet_042", 2)
    assert inst.instance_id == "bullet_042@2" and inst.longest_side == pytest.approx(0.15)
    cloud = inst.cloud()
    assert cloud.points.shape == (2048, 3) and cloud.points[:, 2].min() >= 0.001
    with pytest.raises(ValueError, match="scale_index"):
        object_instance("bullet_042", 5)
    with pytest.raises(ValueError, match=r"bullet_000 \.\. bullet_999"):
        object_instance("bullet_1000", 0)


def test_iter_instances_skips_broken_objects(tmp_path: Path) -> None:
    split = tmp_path / "objects.json"
    split.write_text(json.dumps({"train": ["bullet_168", "bullet_005", "proc_hull_0000"], "test": []}))
    skipped: dict[str, str] = {}
    got = list(iter_instances("train", path=split, skipped=skipped))
    assert [(i.object_id, i.scale_index) for i in got] == [
        (o, s) for o in ("bullet_005", "proc_hull_0000") for s in range(5)
    ]
    assert list(skipped) == ["bullet_168"] and "NaN" in skipped["bullet_168"]
