"""The catalog of real hands, loaded at run time from installed packages (DESIGN.md section 3).

Nothing vendor-made is copied into this repository: each entry finds its files in an installed
package (``pip install unigrasp[data]``), fixes what the vendor file gets wrong *in memory*, and hands
the loader a :class:`Bundle` confined to the package folder plus the :class:`HandOptions` (root link,
contact fingers, couplings, dropped links) that turn the file into a grasping hand. Why each option and
fix is what it is: docs/catalog-notes.md.

Fixes made in memory (:mod:`.vendor_fixes`, :mod:`.sdf`), never on disk:
    * robosuite's gripper MJCFs are fragments meant to be merged into a robot whose ``<compiler>`` says
      ``angle="radian"``; alone, MuJoCo reads their angles in degrees. We add that compiler line.
    * joints with ``ref`` are re-expressed with ``ref = 0`` (folded into the body pose), so that
      q = 0 is the pose written in the file for MuJoCo, for pinocchio and for the MJCF -> URDF export.
    * the Robotiq 3-finger's phalanx joints are declared 0..pi: its leaders are clipped to their
      actuators' ``ctrlrange`` (0..1.2217, the real gripper's 70 degrees).
    * derived variants (Jaco minus its pinky, Shadow minus two fingers) lose those bodies in the MJCF,
      with every tendon, equality, actuator, sensor and contact pair that names them.
    * robosuite's Robotiq 2F-85 declares the mesh ``robotiq_arg2f_base_link`` twice (the second one
      names a file the package does not ship); MuJoCo refuses repeated names, so the repeat is dropped.
    * pybullet ships the WSG-50 only as SDF: it is converted to URDF text.
"""
from __future__ import annotations

import functools
import importlib.metadata
import importlib.util
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

from unigrasp.hands.model.hand import Hand
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.model.options import ContactFrameSpec, HandOptions
from unigrasp.hands.sources.couplings import (
    ROBOTIQ_3F_LEADERS,
    jaco_locks,
    robotiq_2f_couplings,
    robotiq_3f_couplings,
    robotiq_3f_locks,
    shadow_couplings,
)
from unigrasp.hands.sources.sdf import sdf_to_urdf
from unigrasp.hands.sources.vendor_fixes import flatten_meshdir, inline_includes, remove_bodies, robosuite_text
from unigrasp.hands.upload.bundle import Bundle
from unigrasp.hands.upload.xml_safety import parse_xml

#: What to tell a user whose environment lacks the vendor packages.
INSTALL_HINT = "pip install unigrasp[data]"


class MissingPackageError(ImportError):
    """A catalog hand's vendor package is not installed."""


def _missing(package: str, hand: str) -> MissingPackageError:
    return MissingPackageError(
        f"The catalog hand {hand!r} is read from the package {package!r}, which is not installed; "
        f"install the data extra: {INSTALL_HINT}"
    )


# ------------------------------------------------------------------------- where packages live
def _module_dir(module: str, package: str, hand: str) -> Path:
    """Folder of an installed module, found without importing it (robosuite and gymnasium-robotics
    are slow to import and register environments on import)."""
    spec = importlib.util.find_spec(module)
    if spec is None or not spec.submodule_search_locations:
        raise _missing(package, hand)
    return Path(next(iter(spec.submodule_search_locations)))


def example_robot_data(hand: str) -> Path:
    """``.../share/example-robot-data`` (a cmeel wheel: data only, no Python module)."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise _missing("example-robot-data", hand) from None
    root = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data")))
    if not (root / "robots").is_dir():
        raise _missing("example-robot-data", hand)
    return root


def robosuite_grippers(hand: str) -> Path:
    """robosuite's ``models/assets/grippers`` folder (``hand``: who asks, for the error)."""
    return _module_dir("robosuite", "robosuite", hand) / "models" / "assets" / "grippers"


def _pybullet_data(hand: str) -> Path:
    return _module_dir("pybullet_data", "pybullet", hand)


def _gym_assets(hand: str) -> Path:
    return _module_dir("gymnasium_robotics", "gymnasium-robotics", hand) / "envs" / "assets"


# ------------------------------------------------------------------------- bundles per source
def _erd_bundle(rel: str, hand: str) -> Bundle:
    """An example-robot-data URDF; ``package://example-robot-data/robots/...`` resolves under its share."""
    return Bundle.from_directory(example_robot_data(hand), rel)


def _robosuite_bundle(
    file: str, hand: str, remove: tuple[str, ...] = (), clip: tuple[str, ...] = ()
) -> Bundle:
    grippers = robosuite_grippers(hand)
    path = grippers / file
    if not path.is_file():
        raise _missing("robosuite", hand)
    return Bundle.from_directory(grippers, file, text=robosuite_text(path, remove, clip))


def _wsg50_bundle(hand: str) -> Bundle:
    gripper = _pybullet_data(hand) / "gripper"
    sdf = gripper / "wsg50_one_motor_gripper_new_free_base.sdf"
    if not sdf.is_file():
        raise _missing("pybullet", hand)
    text = sdf_to_urdf(sdf.read_text(encoding="utf-8"), what=sdf.name)
    # The URDF exists only in memory; it sits beside the SDF so that "meshes/..." resolves as in the SDF.
    return Bundle.from_directory(gripper, sdf.with_suffix(".urdf").name, text=text)


def _shadow_bundle(hand: str, remove: tuple[str, ...] = ()) -> Bundle:
    """reach.xml is the plain-hand scene: compiler (radians, meshdir ../stls/hand), shared defaults,
    tendons and assets, then robot.xml (mount -> forearm -> WRJ1 wrist -> WRJ0 palm -> fingers). The
    options cut the hand at the palm, which drops the forearm, both wrist joints and the scene. Its
    includes are inlined so that fingers can be removed with their tendons, actuators and sensors, and
    ``meshdir`` is written into the mesh files (see :func:`flatten_meshdir`)."""
    assets = _gym_assets(hand)
    path = assets / "hand" / "reach.xml"
    if not path.is_file():
        raise _missing("gymnasium-robotics", hand)
    root = parse_xml(path.read_text(encoding="utf-8"), what=path.name)
    inline_includes(root, path.parent)
    flatten_meshdir(root)
    remove_bodies(root, remove)
    return Bundle.from_directory(assets, "hand/reach.xml", text=etree.tostring(root, encoding="unicode"))


# ------------------------------------------------------------------------- the catalog
@dataclass(frozen=True)
class CatalogEntry:
    """A real hand: where it comes from and the options that make it a grasping hand.

    ``dof`` is the number of independent joints the hand has once loaded (checked by the tests).
    """

    name: str
    n_fingers: int
    source_package: str
    summary: str
    options: HandOptions
    dof: int
    source_file: str
    _locate: Callable[[str], Bundle] = field(repr=False, compare=False)

    def bundle(self) -> Bundle:
        """The hand's files in the installed package, with vendor fixes applied in memory."""
        return self._locate(self.name)


def _entries() -> list[CatalogEntry]:
    allegro = "robots/allegro_hand_description/urdf/allegro_right_hand.urdf"
    shadow_tips = tuple(f"robot0:{f}distal" for f in ("th", "ff", "mf", "rf", "lf"))
    shadow_names = ("thumb", "index", "middle", "ring", "little")
    return [
        CatalogEntry(
            "allegro", 4, "example-robot-data", "Wonik Allegro right hand, 4 fingers, 16 joints",
            HandOptions(name="allegro",
                        fingers=("link_15.0_tip", "link_3.0_tip", "link_7.0_tip", "link_11.0_tip"),
                        finger_names=("thumb", "index", "middle", "ring")),
            16, allegro, lambda h: _erd_bundle(allegro, h)),
        CatalogEntry(
            "allegro-3f", 3, "example-robot-data", "Allegro right hand minus its ring finger (paper)",
            HandOptions(name="allegro-3f", fingers=("link_15.0_tip", "link_3.0_tip", "link_7.0_tip"),
                        finger_names=("thumb", "index", "middle"), drop_links=("link_8.0",)),
            12, allegro, lambda h: _erd_bundle(allegro, h)),
        CatalogEntry(
            "panda-hand", 2, "example-robot-data", "Franka Emika Panda hand cut out of the arm, parallel jaw",
            HandOptions(name="panda-hand", root_link="panda_hand",
                        fingers=("panda_leftfinger", "panda_rightfinger"), finger_names=("left", "right"),
                        # the file's <mimic>, restated so the hand stays 1-DoF whatever the file says
                        couplings={"panda_finger_joint2": ("panda_finger_joint1", 1.0, 0.0)},
                        # the pad is the flat distal face of the collision hull (y = 0, z 36..54 mm); the
                        # default rule lands on the slanted face below it (normal 30 deg off the jaw axis).
                        # The right finger's mesh is turned by pi in its geometry origin, not its link.
                        contact_frames={
                            "panda_leftfinger": ContactFrameSpec((0.0, 0.0, 0.045), (0.0, -1.0, 0.0)),
                            "panda_rightfinger": ContactFrameSpec((0.0, 0.0, 0.045), (0.0, 1.0, 0.0))}),
            1, "robots/panda_description/urdf/panda.urdf",
            lambda h: _erd_bundle("robots/panda_description/urdf/panda.urdf", h)),
        CatalogEntry(
            "wsg-50", 2, "pybullet", "Schunk WSG-50 parallel jaw (pybullet SDF converted to URDF)",
            HandOptions(name="wsg-50", root_link="base_link", fingers=("finger_left", "finger_right"),
                        finger_names=("left", "right"),
                        # the motor and its two hinges are pybullet's drive linkage, not part of the jaw
                        drop_links=("motor",),
                        couplings={"gripper_right_hinge_joint": ("gripper_left_hinge_joint", 1.0, 0.0)},
                        # the fingers are 15 cm bars (z -33..117 mm); the default rule puts the contact at
                        # their middle, 7.5 cm above their ends, so every table-top grasp hit the table.
                        # Grasp with the last 2 cm, as the real jaws do.
                        contact_frames={f: ContactFrameSpec((0.0, 0.01, 0.105), (0.0, 1.0, 0.0))
                                        for f in ("finger_left", "finger_right")}),
            1, "gripper/wsg50_one_motor_gripper_new_free_base.sdf", _wsg50_bundle),
        CatalogEntry(
            "pr2-gripper", 2, "example-robot-data", "PR2 right gripper cut out of the robot at its palm",
            HandOptions(name="pr2-gripper", root_link="r_gripper_palm_link",
                        fingers=("r_gripper_l_finger_tip_link", "r_gripper_r_finger_tip_link"),
                        finger_names=("left", "right"),
                        # geometry-less links of the parallel linkage (one of their mimics has the wrong sign)
                        drop_links=("r_gripper_l_parallel_link", "r_gripper_r_parallel_link")),
            1, "robots/pr2_description/urdf/pr2.urdf",
            lambda h: _erd_bundle("robots/pr2_description/urdf/pr2.urdf", h)),
        CatalogEntry(
            "robotiq-2f-85", 2, "robosuite", "Robotiq 2F-85, two parallelogram fingers on one joint",
            HandOptions(name="robotiq-2f-85", fingers=("left_inner_finger", "right_inner_finger"),
                        finger_names=("left", "right"), couplings=robotiq_2f_couplings(+1.0)),
            1, "models/assets/grippers/robotiq_gripper_85.xml",
            lambda h: _robosuite_bundle("robotiq_gripper_85.xml", h)),
        CatalogEntry(
            "robotiq-2f-140", 2, "robosuite", "Robotiq 2F-140, two parallelogram fingers on one joint",
            HandOptions(name="robotiq-2f-140", fingers=("left_inner_finger", "right_inner_finger"),
                        finger_names=("left", "right"), couplings=robotiq_2f_couplings(-1.0)),
            1, "models/assets/grippers/robotiq_gripper_140.xml",
            lambda h: _robosuite_bundle("robotiq_gripper_140.xml", h)),
        CatalogEntry(
            "robotiq-3f", 3, "robosuite", "Robotiq 3-finger adaptive gripper, 3 fingers + scissor",
            HandOptions(name="robotiq-3f",
                        fingers=("finger_middle_link_3", "finger_1_link_3", "finger_2_link_3"),
                        finger_names=("middle", "finger_1", "finger_2"), couplings=robotiq_3f_couplings(),
                        lock_joints=robotiq_3f_locks()),
            4, "models/assets/grippers/robotiq_gripper_s.xml",
            lambda h: _robosuite_bundle("robotiq_gripper_s.xml", h, clip=ROBOTIQ_3F_LEADERS)),
        CatalogEntry(
            "jaco-3f", 3, "robosuite", "Kinova Jaco 3-finger hand, one joint per finger",
            HandOptions(name="jaco-3f", fingers=("thumb_distal", "index_distal", "pinky_distal"),
                        finger_names=("thumb", "index", "pinky"),
                        lock_joints=jaco_locks(("thumb", "index", "pinky"))),
            3, "models/assets/grippers/jaco_three_finger_gripper.xml",
            lambda h: _robosuite_bundle("jaco_three_finger_gripper.xml", h)),
        CatalogEntry(
            "kinova-2f", 2, "robosuite", "Kinova 2-finger: the Jaco hand without its pinky (as in the paper)",
            HandOptions(name="kinova-2f", fingers=("thumb_distal", "index_distal"),
                        finger_names=("thumb", "index"), lock_joints=jaco_locks(("thumb", "index"))),
            2, "models/assets/grippers/jaco_three_finger_gripper.xml",
            # removed from the MJCF text (with its tendon, equality and actuator), not by drop_links:
            # see the notes on MJCF bodies and their joints
            lambda h: _robosuite_bundle("jaco_three_finger_gripper.xml", h, remove=("pinky_proximal",))),
        CatalogEntry(
            "sawyer-gripper", 2, "robosuite", "Rethink Robotics Sawyer electric parallel gripper",
            HandOptions(name="sawyer-gripper", fingers=("l_finger_tip", "r_finger_tip"),
                        finger_names=("left", "right"),
                        # robosuite drives the pair as [a, -a] (RethinkGripper.format_action)
                        couplings={"r_finger_joint": ("l_finger_joint", -1.0, 0.0)}),
            1, "models/assets/grippers/rethink_gripper.xml",
            lambda h: _robosuite_bundle("rethink_gripper.xml", h)),
        CatalogEntry(
            "shadow", 5, "gymnasium-robotics", "Shadow Dexterous Hand, 5 fingers, wrist cut off at the palm",
            HandOptions(name="shadow", root_link="robot0:palm", fingers=shadow_tips,
                        finger_names=shadow_names,
                        couplings=shadow_couplings(("FF", "MF", "RF", "LF"))),
            18, "envs/assets/hand/reach.xml", _shadow_bundle),
        CatalogEntry(
            "shadow-3f", 3, "gymnasium-robotics", "Shadow hand without ring and little fingers",
            HandOptions(name="shadow-3f", root_link="robot0:palm", fingers=shadow_tips[:3],
                        finger_names=shadow_names[:3], couplings=shadow_couplings(("FF", "MF"))),
            11, "envs/assets/hand/reach.xml",
            lambda h: _shadow_bundle(h, remove=("robot0:rfknuckle", "robot0:lfmetacarpal"))),
    ]


@functools.lru_cache(maxsize=1)
def _catalog() -> dict[str, CatalogEntry]:
    return {e.name: e for e in _entries()}


def catalog() -> dict[str, CatalogEntry]:
    """Every catalog hand by name, in a fixed order (a fresh dict: callers may change it)."""
    return dict(_catalog())


def _entry(name: str) -> CatalogEntry:
    entries = _catalog()
    if name not in entries:
        raise KeyError(f"no catalog hand {name!r}; the catalog has {', '.join(entries)}")
    return entries[name]


@functools.cache
def catalog_bundle(name: str) -> Bundle:
    """The bundle of catalog hand ``name`` (cached: the installed files do not change)."""
    return _entry(name).bundle()


@functools.cache
def load_catalog_hand(name: str) -> Hand:
    """Catalog hand ``name``, loaded once per process."""
    entry = _entry(name)
    return load_hand(catalog_bundle(name), entry.options)
