"""Object instances: an object id at one of the 5 scales, resting on the table.

An object id is either a Bullet one (``bullet_042``) or a procedural one (``proc_box_0007``). Its source
mesh is checked for defects (broken objects are refused with the reason), put in its most probable
stable pose once (cached), and scaled so that its longest side is OBJECT_SCALES_M[scale_index].
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from unigrasp.clouds.objects.bullet import PREFIX as BULLET_PREFIX
from unigrasp.clouds.objects.bullet import load_bullet_mesh
from unigrasp.clouds.objects.pose import ObjectDefectError, RestPose, mesh_defect, rest_on_table, scaled
from unigrasp.clouds.objects.procedural import make_procedural
from unigrasp.clouds.objects.split import SPLIT_PATH, Split, load_split
from unigrasp.clouds.render import RenderedCloud, render_cloud
from unigrasp.constants import OBJECT_SCALES_M, OBJECT_SEED, TABLE_EPS_M

log = logging.getLogger(__name__)

#: An object lying at its smallest scale must be at least this tall: twice the height of the table points
#: that rendering drops, so that at most half of it disappears into the table.
MIN_HEIGHT_M = 2 * TABLE_EPS_M


@dataclass(frozen=True, eq=False)
class ObjectInstance:
    """One object at one scale, in the table frame (z = 0 is the table, metres).

    mesh : the scaled rest mesh (treat as read-only). scale : the factor from the source mesh (Bullet:
    the OBJ with its URDF scale; procedural: the unit-size shape) to this instance.
    center_mass : (3,) float in the table frame, above the origin.
    """

    object_id: str
    scale_index: int
    mesh: trimesh.Trimesh
    scale: float
    center_mass: np.ndarray

    @property
    def instance_id(self) -> str:
        """'<object_id>@<scale_index>', e.g. 'bullet_042@3'."""
        return f"{self.object_id}@{self.scale_index}"

    @property
    def longest_side(self) -> float:
        """The longest side of the axis-aligned bounding box in the table frame (metres)."""
        return float(self.mesh.extents.max())

    def cloud(self, seed: int = OBJECT_SEED, **kwargs: Any) -> RenderedCloud:
        """The fused 8-view cloud of this instance (render_cloud's keyword arguments pass through)."""
        return render_cloud(self.mesh, seed=seed, **kwargs)


def source_mesh(object_id: str) -> trimesh.Trimesh:
    """The checked, processed source mesh of an object id; ObjectDefectError says why a broken one is refused."""
    raw = load_bullet_mesh(object_id) if object_id.startswith(BULLET_PREFIX) else make_procedural(object_id)
    reason = mesh_defect(raw)
    if reason is not None:
        raise ObjectDefectError(f"{object_id}: {reason}")
    return trimesh.Trimesh(raw.vertices, raw.faces, process=True)


@lru_cache(maxsize=256)
def rest_pose(object_id: str) -> RestPose:
    """The object in its most probable stable pose on the table, at source size (cached; do not modify).

    Raises ObjectDefectError for a broken mesh, and for an object so thin that, lying at its smallest
    scale, it is lower than MIN_HEIGHT_M: most of its cloud would be dropped as table points.
    """
    pose = rest_on_table(source_mesh(object_id), seed=OBJECT_SEED)
    height = float(pose.mesh.extents[2] / pose.mesh.extents.max()) * OBJECT_SCALES_M[0]
    if height < MIN_HEIGHT_M:
        raise ObjectDefectError(
            f"{object_id}: too thin: {1000 * height:.1f} mm tall when lying {100 * OBJECT_SCALES_M[0]:.0f} cm long"
            f" (at least {1000 * MIN_HEIGHT_M:.0f} mm are needed; points below {1000 * TABLE_EPS_M:.0f} mm are table)"
        )
    return pose


def object_instance(object_id: str, scale_index: int) -> ObjectInstance:
    """The object at scale OBJECT_SCALES_M[scale_index] (longest side in metres)."""
    if not 0 <= scale_index < len(OBJECT_SCALES_M):
        raise ValueError(f"scale_index must be in 0..{len(OBJECT_SCALES_M) - 1}, got {scale_index}")
    mesh, com, s = scaled(rest_pose(object_id), OBJECT_SCALES_M[scale_index])
    return ObjectInstance(object_id, scale_index, mesh, s, com)


def object_instances(object_id: str) -> list[ObjectInstance]:
    """All 5 instances of an object, smallest first."""
    return [object_instance(object_id, i) for i in range(len(OBJECT_SCALES_M))]


def iter_instances(
    split: Split, *, path: Path = SPLIT_PATH, skipped: dict[str, str] | None = None
) -> Iterator[ObjectInstance]:
    """Every instance of every object of one side of the committed split, object by object.

    Broken objects are skipped; pass a dict as ``skipped`` to collect object id -> reason.
    """
    for object_id in load_split(split, path):
        try:
            instances = object_instances(object_id)
        except ObjectDefectError as e:
            log.info("skipping %s", e)
            if skipped is not None:
                skipped[object_id] = str(e).split(": ", 1)[-1]
            continue
        yield from instances


def survey(object_ids: list[str]) -> dict[str, str]:
    """Object id -> reason, for the objects among object_ids that cannot be used (loads and rests every one)."""
    broken: dict[str, str] = {}
    for object_id in object_ids:
        try:
            rest_pose(object_id)
        except ObjectDefectError as e:
            broken[object_id] = str(e).split(": ", 1)[-1]
    return broken
