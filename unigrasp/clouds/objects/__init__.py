"""Objects to grasp: pybullet's random_urdfs and seeded procedural shapes, 5 scales each, on the table.

DESIGN.md section 4. ``iter_instances("train")`` yields every :class:`ObjectInstance` of the training
objects; ``object_instance("bullet_042", 2)`` one of them; ``instance.cloud()`` its rendered cloud.
"""

from unigrasp.clouds.objects.bullet import bullet_ids
from unigrasp.clouds.objects.instances import (
    ObjectInstance,
    iter_instances,
    object_instance,
    object_instances,
    rest_pose,
    source_mesh,
    survey,
)
from unigrasp.clouds.objects.pose import ObjectDefectError, is_stable, mesh_defect
from unigrasp.clouds.objects.procedural import procedural_ids
from unigrasp.clouds.objects.split import load_split, make_split

__all__ = [
    "ObjectDefectError",
    "ObjectInstance",
    "bullet_ids",
    "is_stable",
    "iter_instances",
    "load_split",
    "make_split",
    "mesh_defect",
    "object_instance",
    "object_instances",
    "procedural_ids",
    "rest_pose",
    "source_mesh",
    "survey",
]
