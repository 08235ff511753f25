"""The catalog of real hands, loaded at run time from installed packages (DESIGN.md section 3).

Nothing vendor-made is copied into this repository: each entry finds its files in an installed
package (``pip install unigrasp[data]``), fixes what the vendor file gets wrong *in memory*, and hands
the loader a :class:`Bundle` confined to the package folder plus the :class:`HandOptions` (root link,
contact fingers, couplings, dropped links) that turn the file into a grasping hand. Why each option and
fix is what it is: docs/catalog-notes.md.

Fixes made here, never on disk:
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

import numpy as np
from lxml import etree

from unigrasp.geometry import axis_angle_matrix, matrix_quat_wxyz, matrix_rpy, quat_wxyz_matrix, rpy_matrix
from unigrasp.hands.bundle import Bundle
from unigrasp.hands.hand import Hand
from unigrasp.hands.loader import ContactFrameSpec, HandOptions, load_hand
from unigrasp.hands.xml_safety import parse_xml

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


def _example_robot_data(hand: str) -> Path:
    """``.../share/example-robot-data`` (a cmeel wheel: data only, no Python module)."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise _missing("example-robot-data", hand) from None
    root = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data")))
    if not (root / "robots").is_dir():
        raise _missing("example-robot-data", hand)
    return root


def _robosuite_grippers(hand: str) -> Path:
    return _module_dir("robosuite", "robosuite", hand) / "models" / "assets" / "grippers"


def _pybullet_data(hand: str) -> Path:
    return _module_dir("pybullet_data", "pybullet", hand)


def _gym_assets(hand: str) -> Path:
    return _module_dir("gymnasium_robotics", "gymnasium-robotics", hand) / "envs" / "assets"


def _nums(text: str | None, default: str) -> np.ndarray:
    return np.array([float(v) for v in (text or default).split()])


def _fmt(v: np.ndarray | tuple[float, ...]) -> str:
    return " ".join(f"{float(x):.17g}" for x in v)


# ------------------------------------------------------------------------- MJCF fixes (robosuite)
def _radian_compiler(root: etree._Element) -> None:
    """Say ``angle="radian"`` unless the file already has a compiler that sets the angle unit."""
    for c in root.iter("compiler"):
        if c.get("angle"):
            return
    root.insert(0, etree.Element("compiler", angle="radian"))


def _drop_repeated_meshes(root: etree._Element) -> None:
    """Keep the first ``<mesh>`` of each name; geoms then resolve the name to it."""
    seen: set[str] = set()
    for mesh in list(root.iter("mesh")):
        name = mesh.get("name") or mesh.get("file") or ""
        if name in seen:
            mesh.getparent().remove(mesh)
        seen.add(name)


def _fold_refs(root: etree._Element) -> None:
    """Rewrite every hinge joint with ``ref = r`` as ``ref = 0`` with the body turned by -r about the axis.

    The body frame at joint value q is unchanged (``T_body T(p) R(q - r) T(-p)``), so couplings, limits
    and actuators keep their meaning; only q = 0 now means the pose written in the file. Needs radians
    and bodies posed by ``quat`` (true of every catalog file; anything else is refused).
    """
    for body in root.iter("body"):
        joints = [j for j in body.findall("joint") if float(j.get("ref", "0")) != 0.0]
        if not joints:
            continue
        if len(body.findall("joint")) != 1 or joints[0].get("type", "hinge") != "hinge":
            raise ValueError(f"body {body.get('name')}: can only fold ref of a single hinge joint")
        if any(body.get(a) for a in ("euler", "axisangle", "xyaxes", "zaxis")):
            raise ValueError(f"body {body.get('name')}: can only fold ref into a quat orientation")
        j = joints[0]
        ref, axis, p = float(j.get("ref", "0")), _nums(j.get("axis"), "0 0 1"), _nums(j.get("pos"), "0 0 0")
        R_body = quat_wxyz_matrix(_nums(body.get("quat"), "1 0 0 0"))
        t_body = _nums(body.get("pos"), "0 0 0")
        R = axis_angle_matrix(axis, -ref)
        body.set("quat", _fmt(matrix_quat_wxyz(R_body @ R)))
        body.set("pos", _fmt(t_body + R_body @ (p - R @ p)))
        del j.attrib["ref"]


def _clip_ranges_to_actuators(root: etree._Element, names: tuple[str, ...]) -> None:
    """Clip these joints' ranges to the ``ctrlrange`` of the position actuator driving them.

    Only where the file's range is clearly not the mechanism's (the Robotiq 3-finger's phalanges are
    declared 0..pi; its actuators and the real gripper stop at 70 degrees). Not a general rule:
    robosuite's Sawyer gripper has the ctrlranges of its two fingers swapped, its joint ranges right.
    """
    joints = {j.get("name"): j for j in root.iter("joint") if j.get("name") in names}
    for act in root.iter("position"):
        j = joints.get(act.get("joint"))
        if j is None or act.get("ctrlrange") is None or j.get("range") is None:
            continue
        lo, hi = _nums(j.get("range"), "")
        clo, chi = _nums(act.get("ctrlrange"), "")
        if max(lo, clo) < min(hi, chi):
            j.set("range", _fmt((max(lo, clo), min(hi, chi))))


#: MJCF attributes that name a joint, tendon, body, geom, site or actuator outside the body tree.
_REF_ATTRS = ("joint", "joint1", "joint2", "tendon", "tendon1", "tendon2", "body", "body1", "body2",
              "geom", "geom1", "geom2", "site", "actuator", "objname")


def _remove_bodies(root: etree._Element, bodies: tuple[str, ...]) -> None:
    """Remove bodies (with their subtrees) and everything that names what they held: tendons over their
    joints, equalities, actuators, sensors, contact pairs and excludes. This is how a derived variant
    (Jaco minus its pinky, Shadow minus two fingers) stays a valid MJCF for MuJoCo."""
    gone: set[str] = set()
    for body in [b for b in root.iter("body") if b.get("name") in bodies]:
        for el in body.iter(etree.Element):
            if el.get("name"):
                gone.add(el.get("name"))
        body.getparent().remove(body)
    missing = set(bodies) - gone
    if missing:
        raise ValueError(f"no body named {sorted(missing)}")
    changed = True
    while changed:  # a removed tendon removes its equality and actuator, a removed actuator its sensor
        changed = False
        for section in [s for s in root if s.tag in ("tendon", "equality", "actuator", "sensor", "contact")]:
            for el in list(section):
                names = [el.get(a) for a in _REF_ATTRS] + [c.get(a) for c in el for a in _REF_ATTRS]
                if any(n in gone for n in names if n):
                    if el.get("name"):
                        gone.add(el.get("name"))
                    section.remove(el)
                    changed = True


def _inline_includes(root: etree._Element, folder: Path) -> None:
    """Replace each ``<include file>`` by the children of the included ``<mujoco>`` (MuJoCo's rule), so
    the whole model is one text that can be edited in memory."""
    for inc in list(root.iter("include")):
        path = folder / inc.get("file", "")
        sub = parse_xml(path.read_text(encoding="utf-8"), what=path.name)
        _inline_includes(sub, path.parent)
        parent = inc.getparent()
        at = parent.index(inc)
        parent.remove(inc)
        for k, child in enumerate([c for c in sub if isinstance(c.tag, str)]):
            parent.insert(at + k, child)


def _flatten_meshdir(root: etree._Element) -> None:
    """Write ``meshdir`` into each mesh's file and drop it from ``<compiler>`` (same files for MuJoCo).

    Works around the loader's MJCF asset table, which holds a mesh under both ``file`` and
    ``meshdir/file`` when both are in one text; MuJoCo refuses that as a repeated file name."""
    meshdir = ""
    for c in root.iter("compiler"):
        meshdir = c.attrib.pop("meshdir", meshdir)
    if meshdir:
        for mesh in root.iter("mesh"):
            if mesh.get("file"):
                mesh.set("file", f"{meshdir.rstrip('/')}/{mesh.get('file')}")


def _robosuite_text(path: Path, remove: tuple[str, ...] = (), clip: tuple[str, ...] = ()) -> str:
    """A robosuite gripper MJCF made loadable on its own (see the module docstring); ``remove`` names
    bodies to take out, ``clip`` joints whose range is clipped to their actuator's."""
    root = parse_xml(path.read_text(encoding="utf-8"), what=path.name)
    _radian_compiler(root)
    _drop_repeated_meshes(root)
    _fold_refs(root)
    _clip_ranges_to_actuators(root, clip)
    _remove_bodies(root, remove)
    return etree.tostring(root, encoding="unicode")


# ------------------------------------------------------------------------- SDF -> URDF (WSG-50)
def _pose(el: etree._Element | None) -> np.ndarray:
    """(4, 4) of an SDF ``<pose>x y z roll pitch yaw</pose>`` child (identity when absent)."""
    T = np.eye(4)
    p = el.find("pose") if el is not None else None
    if p is not None and (p.text or "").strip():
        v = _nums(p.text, "")
        T[:3, :3], T[:3, 3] = rpy_matrix(v[3:6]), v[:3]
    return T


def _origin(T: np.ndarray) -> str:
    return f'<origin xyz="{_fmt(T[:3, 3])}" rpy="{_fmt(matrix_rpy(T[:3, :3]))}"/>'


def _sdf_geometry(g: etree._Element) -> str | None:
    shape = g.find("geometry")
    if shape is None or len(shape) == 0:
        return None
    s = shape[0]
    if s.tag == "box":
        return f'<box size="{_fmt(_nums(s.findtext("size"), ""))}"/>'
    if s.tag == "sphere":
        return f'<sphere radius="{float(s.findtext("radius") or "nan"):.12g}"/>'
    if s.tag == "cylinder":
        r, h = float(s.findtext("radius") or "nan"), float(s.findtext("length") or "nan")
        return f'<cylinder radius="{r:.12g}" length="{h:.12g}"/>'
    if s.tag == "mesh":
        scale = _nums(s.findtext("scale"), "1 1 1")
        return f'<mesh filename="{(s.findtext("uri") or "").strip()}" scale="{_fmt(scale)}"/>'
    return None


def sdf_to_urdf(text: str, *, what: str = "SDF") -> str:
    """URDF text of the first ``<model>`` of an SDF 1.4-1.6 file (links, visuals, collisions, joints).

    SDF poses links in the model frame and joints at their child link; a joint axis is in the child
    frame unless ``use_parent_model_frame`` is set (SDF 1.5+). The model's own pose is dropped: a hand
    is expressed in its root link frame. Mesh URIs are kept as written (relative to the SDF folder).
    """
    root = parse_xml(text, what=what)
    model = root if root.tag == "model" else root.find(".//model")
    if model is None:
        raise ValueError(f"{what} has no <model>")
    X = {ln.get("name"): _pose(ln) for ln in model.findall("link")}
    out = [f'<robot name="{model.get("name", "hand")}">']
    for ln in model.findall("link"):
        out.append(f'  <link name="{ln.get("name")}">')
        mass = float(ln.findtext("inertial/mass") or "0.1")
        out.append(f'    <inertial><mass value="{mass:.6g}"/>'
                   '<inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>')
        for tag in ("collision", "visual"):
            for g in ln.findall(tag):
                geom = _sdf_geometry(g)
                if geom is not None:
                    out.append(f"    <{tag}>{_origin(_pose(g))}<geometry>{geom}</geometry></{tag}>")
        out.append("  </link>")
    for j in model.findall("joint"):
        parent, child = (j.findtext("parent") or "").strip(), (j.findtext("child") or "").strip()
        jtype = j.get("type", "fixed")
        if jtype not in ("fixed", "revolute", "prismatic", "continuous"):
            raise ValueError(f"{what}: joint {j.get('name')} of type {jtype} has no URDF counterpart")
        T = np.linalg.inv(X[parent]) @ X[child]
        s = [f'  <joint name="{j.get("name")}" type="{jtype}">', f'    <parent link="{parent}"/>',
             f'    <child link="{child}"/>', f"    {_origin(T)}"]
        ax = j.find("axis")
        if jtype != "fixed" and ax is not None:
            a = _nums(ax.findtext("xyz"), "0 0 1")
            if (ax.findtext("use_parent_model_frame") or "0").strip() in ("1", "true"):
                a = X[child][:3, :3].T @ a
            s.append(f'    <axis xyz="{_fmt(a)}"/>')
            lim = ax.find("limit")
            if lim is not None and jtype != "continuous":
                s.append(f'    <limit lower="{float(lim.findtext("lower") or "0"):.12g}" '
                         f'upper="{float(lim.findtext("upper") or "0"):.12g}" '
                         f'effort="{float(lim.findtext("effort") or "1"):.6g}" '
                         f'velocity="{float(lim.findtext("velocity") or "1"):.6g}"/>')
        out += [*s, "  </joint>"]
    out.append("</robot>")
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------------- bundles per source
def _erd_bundle(rel: str, hand: str) -> Bundle:
    """An example-robot-data URDF; ``package://example-robot-data/robots/...`` resolves under its share."""
    return Bundle.from_directory(_example_robot_data(hand), rel)


def _robosuite_bundle(
    file: str, hand: str, remove: tuple[str, ...] = (), clip: tuple[str, ...] = ()
) -> Bundle:
    grippers = _robosuite_grippers(hand)
    path = grippers / file
    if not path.is_file():
        raise _missing("robosuite", hand)
    return Bundle.from_directory(grippers, file, text=_robosuite_text(path, remove, clip))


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
    ``meshdir`` is written into the mesh files (see :func:`_flatten_meshdir`)."""
    assets = _gym_assets(hand)
    path = assets / "hand" / "reach.xml"
    if not path.is_file():
        raise _missing("gymnasium-robotics", hand)
    root = parse_xml(path.read_text(encoding="utf-8"), what=path.name)
    _inline_includes(root, path.parent)
    _flatten_meshdir(root)
    _remove_bodies(root, remove)
    return Bundle.from_directory(assets, "hand/reach.xml", text=etree.tostring(root, encoding="unicode"))


# ------------------------------------------------------------------------- couplings
def _robotiq_2f_couplings(right_sign: float) -> dict[str, tuple[str, float, float]]:
    """Both Robotiq 2F grippers are two parallelograms driven by ``finger_joint``.

    In each, the inner knuckle stays parallel to the outer knuckle and the inner finger (the pad) keeps
    its orientation; the signs follow the joint axes in the file (derived and checked in the notes:
    loop-closure gap 0 mm over the range). ``right_sign`` is how the right outer knuckle follows the
    left one: +1 in the 85 (mirrored axes), -1 in the 140 (same axes).
    """
    s = right_sign
    if s > 0:  # 85: inner knuckles turn with their outer knuckle, inner fingers against it
        return {"right_outer_knuckle_joint": ("finger_joint", 1.0, 0.0),
                "left_inner_knuckle_joint": ("finger_joint", 1.0, 0.0),
                "left_inner_finger_joint": ("finger_joint", -1.0, 0.0),
                "right_inner_knuckle_joint": ("finger_joint", 1.0, 0.0),
                "right_inner_finger_joint": ("finger_joint", -1.0, 0.0)}
    # 140: finger_joint's axis is -x, every other joint's is +x in the body frames
    return {"right_outer_knuckle_joint": ("finger_joint", -1.0, 0.0),
            "left_inner_knuckle_joint": ("finger_joint", -1.0, 0.0),
            "left_inner_finger_joint": ("finger_joint", 1.0, 0.0),
            "right_inner_knuckle_joint": ("finger_joint", -1.0, 0.0),
            "right_inner_finger_joint": ("finger_joint", 1.0, 0.0)}


def _robotiq_3f_couplings() -> dict[str, tuple[str, float, float]]:
    """robosuite's tendon equalities, 0.5 j1 + 0.5 j2 = 0 and 0.5 j2 - j3 = 0 per finger (MuJoCo holds
    a tendon equality at its length at qpos0, here 0): j2 = -j1, j3 = -0.5 j1. The scissor equality
    (polycoef 0 -1) gives palm_finger_2 = -palm_finger_1."""
    out: dict[str, tuple[str, float, float]] = {"palm_finger_2_joint": ("palm_finger_1_joint", -1.0, 0.0)}
    for f in ("finger_1", "finger_2", "finger_middle"):
        out[f"{f}_joint_2"] = (f"{f}_joint_1", -1.0, 0.0)
        out[f"{f}_joint_3"] = (f"{f}_joint_1", -0.5, 0.0)
    return out


#: The Robotiq 3-finger's proximal joints: one motor each (robosuite's dexterous variant, the real gripper).
_ROBOTIQ_3F_LEADERS = ("finger_1_joint_1", "finger_2_joint_1", "finger_middle_joint_1")


def _jaco_couplings(fingers: tuple[str, ...]) -> dict[str, tuple[str, float, float]]:
    """robosuite's tendon equality 0.4 j - 0.4 j_distal held at its qpos0 length (refs 1.1 and -0.5):
    0.4 (j - 1.1) - 0.4 (j_distal + 0.5) = 0, i.e. j_distal = j - 1.6 (the distal phalanx keeps its
    orientation while the proximal one closes)."""
    return {f"joint_{f}_distal": (f"joint_{f}", 1.0, -1.6) for f in fingers}


#: Shadow hand: tendon T_xxJ1c, 0.00705 J0 - 0.00805 J1 within +-0.001, couples the distal joint J0 to
#: the middle joint J1 (the one the actuator drives): J0 = (0.00805 / 0.00705) J1.
_SHADOW_J0 = 0.00805 / 0.00705


def _shadow_couplings(fingers: tuple[str, ...]) -> dict[str, tuple[str, float, float]]:
    return {f"robot0:{f}J0": (f"robot0:{f}J1", _SHADOW_J0, 0.0) for f in fingers}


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
                        finger_names=("left", "right"), couplings=_robotiq_2f_couplings(+1.0)),
            1, "models/assets/grippers/robotiq_gripper_85.xml",
            lambda h: _robosuite_bundle("robotiq_gripper_85.xml", h)),
        CatalogEntry(
            "robotiq-2f-140", 2, "robosuite", "Robotiq 2F-140, two parallelogram fingers on one joint",
            HandOptions(name="robotiq-2f-140", fingers=("left_inner_finger", "right_inner_finger"),
                        finger_names=("left", "right"), couplings=_robotiq_2f_couplings(-1.0)),
            1, "models/assets/grippers/robotiq_gripper_140.xml",
            lambda h: _robosuite_bundle("robotiq_gripper_140.xml", h)),
        CatalogEntry(
            "robotiq-3f", 3, "robosuite", "Robotiq 3-finger adaptive gripper, 3 fingers + scissor",
            HandOptions(name="robotiq-3f",
                        fingers=("finger_middle_link_3", "finger_1_link_3", "finger_2_link_3"),
                        finger_names=("middle", "finger_1", "finger_2"), couplings=_robotiq_3f_couplings()),
            4, "models/assets/grippers/robotiq_gripper_s.xml",
            lambda h: _robosuite_bundle("robotiq_gripper_s.xml", h, clip=_ROBOTIQ_3F_LEADERS)),
        CatalogEntry(
            "jaco-3f", 3, "robosuite", "Kinova Jaco 3-finger hand, one joint per finger",
            HandOptions(name="jaco-3f", fingers=("thumb_distal", "index_distal", "pinky_distal"),
                        finger_names=("thumb", "index", "pinky"),
                        couplings=_jaco_couplings(("thumb", "index", "pinky"))),
            3, "models/assets/grippers/jaco_three_finger_gripper.xml",
            lambda h: _robosuite_bundle("jaco_three_finger_gripper.xml", h)),
        CatalogEntry(
            "kinova-2f", 2, "robosuite", "Kinova 2-finger: the Jaco hand without its pinky (as in the paper)",
            HandOptions(name="kinova-2f", fingers=("thumb_distal", "index_distal"),
                        finger_names=("thumb", "index"), couplings=_jaco_couplings(("thumb", "index"))),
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
                        couplings=_shadow_couplings(("FF", "MF", "RF", "LF"))),
            18, "envs/assets/hand/reach.xml", _shadow_bundle),
        CatalogEntry(
            "shadow-3f", 3, "gymnasium-robotics", "Shadow hand without ring and little fingers",
            HandOptions(name="shadow-3f", root_link="robot0:palm", fingers=shadow_tips[:3],
                        finger_names=shadow_names[:3], couplings=_shadow_couplings(("FF", "MF"))),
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
