"""In-memory fixes of vendor MJCF files (robosuite, gymnasium-robotics), never written to disk.

Why each fix exists: the catalog's module docstring and docs/catalog-notes.md.
"""

from __future__ import annotations

from pathlib import Path

from lxml import etree

from unigrasp.geometry import axis_angle_matrix, matrix_quat_wxyz, quat_wxyz_matrix
from unigrasp.hands.model.description import format_floats, parse_floats
from unigrasp.hands.upload.xml_safety import parse_xml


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
        ref = float(j.get("ref", "0"))
        axis, p = parse_floats(j.get("axis"), "0 0 1"), parse_floats(j.get("pos"), "0 0 0")
        R_body = quat_wxyz_matrix(parse_floats(body.get("quat"), "1 0 0 0"))
        t_body = parse_floats(body.get("pos"), "0 0 0")
        R = axis_angle_matrix(axis, -ref)
        body.set("quat", format_floats(matrix_quat_wxyz(R_body @ R)))
        body.set("pos", format_floats(t_body + R_body @ (p - R @ p)))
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
        lo, hi = parse_floats(j.get("range"), "")
        clo, chi = parse_floats(act.get("ctrlrange"), "")
        if max(lo, clo) < min(hi, chi):
            j.set("range", format_floats((max(lo, clo), min(hi, chi))))


#: MJCF attributes that name a joint, tendon, body, geom, site or actuator outside the body tree.
_REF_ATTRS = ("joint", "joint1", "joint2", "tendon", "tendon1", "tendon2", "body", "body1", "body2",
              "geom", "geom1", "geom2", "site", "actuator", "objname")


def remove_bodies(root: etree._Element, bodies: tuple[str, ...]) -> None:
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


def inline_includes(root: etree._Element, folder: Path) -> None:
    """Replace each ``<include file>`` by the children of the included ``<mujoco>`` (MuJoCo's rule), so
    the whole model is one text that can be edited in memory."""
    for inc in list(root.iter("include")):
        path = folder / inc.get("file", "")
        sub = parse_xml(path.read_text(encoding="utf-8"), what=path.name)
        inline_includes(sub, path.parent)
        parent = inc.getparent()
        at = parent.index(inc)
        parent.remove(inc)
        for k, child in enumerate([c for c in sub if isinstance(c.tag, str)]):
            parent.insert(at + k, child)


def flatten_meshdir(root: etree._Element) -> None:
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


def robosuite_text(path: Path, remove: tuple[str, ...] = (), clip: tuple[str, ...] = ()) -> str:
    """A robosuite gripper MJCF made loadable on its own (see the module docstring); ``remove`` names
    bodies to take out, ``clip`` joints whose range is clipped to their actuator's."""
    root = parse_xml(path.read_text(encoding="utf-8"), what=path.name)
    _radian_compiler(root)
    _drop_repeated_meshes(root)
    _fold_refs(root)
    _clip_ranges_to_actuators(root, clip)
    remove_bodies(root, remove)
    return etree.tostring(root, encoding="unicode")
