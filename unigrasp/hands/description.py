"""A hand description in one form for both input formats: URDF text for pinocchio plus link geometry.

URDF is parsed directly (after :func:`unigrasp.hands.xml_safety.check_xml`). MJCF is compiled by
MuJoCo itself -- the reference semantics of MJCF (defaults, classes, includes, angle units, mesh
re-centring) -- from an in-memory asset table, so MuJoCo never opens a file the bundle did not
vouch for; its compiled body tree is then written out as URDF text. Pinocchio builds the kinematics
from that URDF in both cases, so frames and geometry come from one source and always agree.

Geometry : primitive or mesh, posed in its link frame; ``collision`` tells collision from visual.
Couplings : follower joint -> (leader joint, multiplier, offset), from URDF ``<mimic>`` or MJCF
joint equality constraints.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import trimesh
from lxml import etree

from unigrasp.errors import HandFormatError

if TYPE_CHECKING:
    from unigrasp.hands.bundle import Bundle

log = logging.getLogger(__name__)


@dataclass
class Geometry:
    """One collision or visual shape of a link.

    kind : "box" (size = full extents), "cylinder" (radius, length, along z), "sphere" (radius,),
    "capsule" (radius, length of the cylindrical part, along z), "ellipsoid" (radii), "mesh".
    T : (4, 4) shape frame in the link frame. mesh : vertices/faces in the shape frame (kind == "mesh").
    """

    kind: str
    T: np.ndarray
    size: tuple[float, ...] = ()
    mesh: trimesh.Trimesh | None = None
    collision: bool = True

    def to_trimesh(self) -> trimesh.Trimesh:
        """The shape as a triangle mesh in the link frame."""
        if self.kind == "mesh":
            assert self.mesh is not None
            m = self.mesh.copy()
        elif self.kind == "box":
            m = trimesh.creation.box(extents=self.size)
        elif self.kind == "cylinder":
            m = trimesh.creation.cylinder(radius=self.size[0], height=self.size[1], sections=24)
        elif self.kind == "sphere":
            m = trimesh.creation.icosphere(subdivisions=2, radius=self.size[0])
        elif self.kind == "capsule":
            m = trimesh.creation.capsule(radius=self.size[0], height=self.size[1], count=[16, 16])
        elif self.kind == "ellipsoid":
            m = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
            m.apply_scale(self.size)
        else:  # pragma: no cover - kinds are produced by this module only
            raise HandFormatError(f"unknown geometry kind {self.kind}")
        m.apply_transform(self.T)
        return m


@dataclass
class Description:
    """A hand description: URDF text for pinocchio, geometry per link, couplings, and the format read."""

    urdf: str
    format: str
    root_link: str
    geometry: dict[str, list[Geometry]] = field(default_factory=dict)
    couplings: dict[str, tuple[str, float, float]] = field(default_factory=dict)
    joint_types: dict[str, str] = field(default_factory=dict)


# ------------------------------------------------------------------------- small maths
def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw -> (3, 3) rotation, R = Rz(y) Ry(p) Rx(r)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def matrix_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """(3, 3) rotation -> URDF roll-pitch-yaw (inverse of :func:`rpy_matrix`)."""
    sp = -R[2, 0]
    if abs(sp) < 1.0 - 1e-12:
        return (math.atan2(R[2, 1], R[2, 2]), math.asin(sp), math.atan2(R[1, 0], R[0, 0]))
    # Gimbal lock: pitch = +-90 deg; put everything in yaw.
    p = math.copysign(math.pi / 2, sp)
    return (0.0, p, math.atan2(-R[0, 1], R[1, 1]))


def quat_wxyz_matrix(q: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) -> (3, 3) rotation."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def homogeneous(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _floats(text: str | None, n: int, default: float, what: str) -> np.ndarray:
    if text is None:
        return np.full(n, default)
    try:
        v = np.array([float(t) for t in text.split()])
    except ValueError:
        raise HandFormatError(f"{what}: expected {n} numbers, got {text!r}") from None
    if v.size == 1 and n > 1:
        v = np.full(n, v[0])
    if v.size != n or not np.all(np.isfinite(v)):
        raise HandFormatError(f"{what}: expected {n} finite numbers, got {text!r}")
    return v


def _origin(el: etree._Element | None, what: str) -> np.ndarray:
    if el is None:
        return np.eye(4)
    xyz = _floats(el.get("xyz"), 3, 0.0, f"{what} origin xyz")
    rpy = _floats(el.get("rpy"), 3, 0.0, f"{what} origin rpy")
    return homogeneous(rpy_matrix(rpy), xyz)


# ------------------------------------------------------------------------- URDF
def _urdf_geometry(el: etree._Element, link: str, bundle: Bundle, collision: bool) -> Geometry | None:
    from unigrasp.hands.meshes import load_mesh

    what = f"link {link!r} {'collision' if collision else 'visual'}"
    T = _origin(el.find("origin"), what)
    g = el.find("geometry")
    if g is None or len(g) == 0:
        raise HandFormatError(f"{what} has no <geometry>")
    shape = g[0]
    tag = shape.tag
    if tag == "box":
        return Geometry("box", T, tuple(_floats(shape.get("size"), 3, math.nan, f"{what} box size")), None, collision)
    if tag in ("cylinder", "capsule"):
        r = _floats(shape.get("radius"), 1, math.nan, f"{what} {tag} radius")[0]
        h = _floats(shape.get("length"), 1, math.nan, f"{what} {tag} length")[0]
        return Geometry(tag, T, (r, h), None, collision)
    if tag == "sphere":
        r = _floats(shape.get("radius"), 1, math.nan, f"{what} sphere radius")[0]
        return Geometry("sphere", T, (r,), None, collision)
    if tag == "mesh":
        ref = shape.get("filename")
        if not ref:
            raise HandFormatError(f"{what} <mesh> has no filename")
        scale = _floats(shape.get("scale"), 3, 1.0, f"{what} mesh scale")
        path = bundle.resolve(ref)
        mesh = load_mesh(path, bundle.limits, scale=tuple(scale))
        return Geometry("mesh", T, (), mesh, collision)
    raise HandFormatError(f"{what}: unsupported geometry <{tag}>; use box, cylinder, sphere or mesh")


def parse_urdf(bundle: Bundle) -> Description:
    """Read a URDF bundle: links' geometry, mimic couplings, and the root link."""
    from unigrasp.hands.xml_safety import parse_xml

    root = parse_xml(bundle.text)
    links = {el.get("name"): el for el in root.findall("link")}
    if not links:
        raise HandFormatError("the URDF has no <link>")
    geometry: dict[str, list[Geometry]] = {}
    for name, el in links.items():
        geoms = [_urdf_geometry(c, name, bundle, True) for c in el.findall("collision")]
        geoms += [_urdf_geometry(v, name, bundle, False) for v in el.findall("visual")]
        geometry[name] = [g for g in geoms if g is not None]
    joints = root.findall("joint")
    names = {j.get("name") for j in joints}
    children = {j.find("child").get("link") for j in joints if j.find("child") is not None}
    roots = [n for n in links if n not in children]
    if len(roots) != 1:
        raise HandFormatError(f"the URDF must have exactly one root link, found {roots}")
    couplings: dict[str, tuple[str, float, float]] = {}
    types: dict[str, str] = {}
    for j in joints:
        jname = j.get("name")
        types[jname] = j.get("type", "")
        m = j.find("mimic")
        if m is None or types[jname] == "fixed":
            continue
        leader = m.get("joint")
        if leader not in names:
            log.warning("joint %s mimics %r, which does not exist: mimic ignored", jname, leader)
            continue
        mult = _floats(m.get("multiplier"), 1, 1.0, f"joint {jname} mimic multiplier")[0]
        off = _floats(m.get("offset"), 1, 0.0, f"joint {jname} mimic offset")[0]
        couplings[jname] = (leader, float(mult), float(off))
    return Description(bundle.text, "urdf", roots[0], geometry, couplings, types)


# ------------------------------------------------------------------------- MJCF
_MJ_SPHERE, _MJ_CAPSULE, _MJ_ELLIPSOID, _MJ_CYLINDER, _MJ_BOX, _MJ_MESH = 2, 3, 4, 5, 6, 7
_MJ_FREE, _MJ_BALL, _MJ_SLIDE, _MJ_HINGE = 0, 1, 2, 3
_MJ_EQ_JOINT = 2


def _fmt(v: np.ndarray | tuple[float, ...]) -> str:
    return " ".join(f"{float(x):.17g}" for x in v)


def _urdf_joint(name: str, jtype: str, parent: str, child: str, T: np.ndarray, axis: np.ndarray | None = None,
                limits: tuple[float, float] | None = None) -> str:
    s = f'  <joint name="{name}" type="{jtype}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    s += f'    <origin xyz="{_fmt(T[:3, 3])}" rpy="{_fmt(matrix_rpy(T[:3, :3]))}"/>\n'
    if axis is not None:
        s += f'    <axis xyz="{_fmt(axis)}"/>\n'
    if limits is not None:
        s += f'    <limit lower="{limits[0]:.17g}" upper="{limits[1]:.17g}" effort="10" velocity="1"/>\n'
    return s + "  </joint>\n"


def _urdf_link(name: str) -> str:
    # Pinocchio needs a mass to keep a link; the inertia does not matter for kinematics.
    return (f'  <link name="{name}"><inertial><mass value="0.01"/>'
            '<inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial></link>\n')


def _mjcf_assets(bundle: Bundle) -> dict[str, bytes]:
    """Every file the MJCF references, read through the bundle (confined, included files checked), under
    each name MuJoCo may look it up by in its virtual file system: as written, and joined to the
    compiler's meshdir / texturedir / assetdir."""
    from unigrasp.hands.meshes import check_mesh_bytes

    refs = bundle.references()
    dirs = {r.kind: r.ref for r in refs if r.kind in ("meshdir", "texturedir", "assetdir")}
    assets: dict[str, bytes] = {}
    for r in refs:
        if r.path is None or r.kind in ("meshdir", "texturedir", "assetdir"):
            continue
        data = r.path.read_bytes()
        if r.kind == "mesh":
            check_mesh_bytes(r.ref, data, bundle.limits)
        keys = {r.ref}
        prefix = dirs.get("texturedir" if r.kind == "texture" else "meshdir", dirs.get("assetdir"))
        if prefix and r.kind != "include":
            keys |= {f"{prefix.rstrip('/')}/{r.ref}", os.path.normpath(os.path.join(prefix, r.ref))}
        for key in keys:
            assets[key] = data
    return assets


def parse_mjcf(bundle: Bundle) -> Description:
    """Compile an MJCF with MuJoCo (files from the bundle only) and express it as URDF + geometry."""
    import mujoco

    assets = _mjcf_assets(bundle)
    try:
        m = mujoco.MjModel.from_xml_string(bundle.text, assets)
    except (ValueError, mujoco.FatalError) as e:  # MuJoCo reports XML errors as ValueError
        raise HandFormatError(f"MuJoCo could not compile the MJCF: {e}") from None

    body_names = [m.body(i).name or f"body{i}" for i in range(m.nbody)]
    top = [i for i in range(1, m.nbody) if m.body_parentid[i] == 0]
    if not top:
        raise HandFormatError("the MJCF worldbody has no <body>")
    root_link = body_names[top[0]] if len(top) == 1 else "world"
    model_name = bytes(m.names[: m.names.find(b"\0")]).decode(errors="replace") or "hand"
    parts = [f'<robot name="{model_name}">\n', _urdf_link(root_link)]
    types: dict[str, str] = {}
    for i in range(1, m.nbody):
        parent = body_names[m.body_parentid[i]]
        if m.body_parentid[i] == 0 and root_link != "world":
            continue  # the single top body is the root: its pose in the world is irrelevant
        T_body = homogeneous(quat_wxyz_matrix(m.body_quat[i]), m.body_pos[i])
        jids = [j for j in range(m.njnt) if m.jnt_bodyid[j] == i]
        prev, T = parent, T_body
        for k, j in enumerate(jids):
            jname = m.joint(j).name or f"{body_names[i]}_joint{k}"
            jt = int(m.jnt_type[j])
            if jt == _MJ_FREE and m.body_parentid[i] == 0:
                continue
            if jt not in (_MJ_SLIDE, _MJ_HINGE):
                raise HandFormatError(f"joint {jname} is a ball or free joint: a hand needs hinge or slide joints")
            c = np.asarray(m.jnt_pos[j], dtype=float)
            T = T @ homogeneous(np.eye(3), c)
            limited = bool(m.jnt_limited[j]) if hasattr(m, "jnt_limited") else True
            rng = (float(m.jnt_range[j][0]), float(m.jnt_range[j][1]))
            if jt == _MJ_HINGE:
                utype = "revolute" if limited else "continuous"
            else:
                if not limited:
                    raise HandFormatError(f"slide joint {jname} has no range: give it limited='true' range='a b'")
                utype = "prismatic"
            types[jname] = utype
            link = f"{body_names[i]}__{jname}"
            parts.append(_urdf_link(link))
            parts.append(_urdf_joint(jname, utype, prev, link, T, m.jnt_axis[j], rng if utype != "continuous" else None))
            prev, T = link, homogeneous(np.eye(3), -c)
        parts.append(_urdf_link(body_names[i]))
        parts.append(_urdf_joint(f"{body_names[i]}__fixed", "fixed", prev, body_names[i], T))
    parts.append("</robot>\n")

    geometry: dict[str, list[Geometry]] = {name: [] for name in body_names}
    for g in range(m.ngeom):
        b = int(m.geom_bodyid[g])
        if b == 0:
            continue
        gt = int(m.geom_type[g])
        T = homogeneous(quat_wxyz_matrix(m.geom_quat[g]), m.geom_pos[g])
        sz = m.geom_size[g]
        collision = bool(m.geom_contype[g] or m.geom_conaffinity[g])
        if gt == _MJ_BOX:
            geom = Geometry("box", T, tuple(2 * sz), None, collision)
        elif gt == _MJ_SPHERE:
            geom = Geometry("sphere", T, (float(sz[0]),), None, collision)
        elif gt in (_MJ_CAPSULE, _MJ_CYLINDER):
            geom = Geometry("capsule" if gt == _MJ_CAPSULE else "cylinder", T, (float(sz[0]), float(2 * sz[1])),
                            None, collision)
        elif gt == _MJ_ELLIPSOID:
            geom = Geometry("ellipsoid", T, tuple(sz), None, collision)
        elif gt == _MJ_MESH:
            mid = int(m.geom_dataid[g])
            va, vn = m.mesh_vertadr[mid], m.mesh_vertnum[mid]
            fa, fn = m.mesh_faceadr[mid], m.mesh_facenum[mid]
            mesh = trimesh.Trimesh(m.mesh_vert[va:va + vn].copy(), m.mesh_face[fa:fa + fn].copy(), process=False)
            geom = Geometry("mesh", T, (), mesh, collision)
        else:
            continue  # planes, height fields and SDFs are not hand geometry
        geometry[body_names[b]].append(geom)
    if root_link == "world":
        geometry.setdefault("world", [])

    couplings: dict[str, tuple[str, float, float]] = {}
    for e in range(m.neq):
        if int(m.eq_type[e]) != _MJ_EQ_JOINT or not m.eq_active0[e] or m.eq_obj2id[e] < 0:
            continue
        follower, leader = m.joint(int(m.eq_obj1id[e])).name, m.joint(int(m.eq_obj2id[e])).name
        c0, c1 = float(m.eq_data[e][0]), float(m.eq_data[e][1])
        if np.any(np.abs(m.eq_data[e][2:5]) > 1e-12):
            log.warning("equality %s -> %s is nonlinear; only its linear part is kept", follower, leader)
        couplings[follower] = (leader, c1, c0)
    return Description("".join(parts), "mjcf", root_link, geometry, couplings, types)


def parse_description(bundle: Bundle) -> Description:
    """Dispatch on the bundle's format."""
    if bundle.format == "urdf":
        return parse_urdf(bundle)
    if bundle.format == "mjcf":
        return parse_mjcf(bundle)
    raise HandFormatError(f"unknown hand format {bundle.format!r}")

