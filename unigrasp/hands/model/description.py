"""A hand description in one form for both input formats: URDF text for pinocchio plus link geometry.

URDF is parsed directly (after :func:`unigrasp.hands.upload.xml_safety.check_xml`). MJCF is compiled by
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
from typing import TYPE_CHECKING

import numpy as np
import trimesh
from lxml import etree

from unigrasp.errors import HandFormatError, UnsupportedFormatError
from unigrasp.geometry import axis_angle_matrix, homogeneous, matrix_rpy, quat_wxyz_matrix, rpy_matrix

if TYPE_CHECKING:
    from unigrasp.hands.upload.bundle import Bundle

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
    #: MJCF bodies with joints become a chain of URDF links; body -> the chain's first link, so that
    #: dropping a body drops its joints too.
    chain_top: dict[str, str] = field(default_factory=dict)
    #: What the parser fixed or ignored, for the user (``Hand.info["warnings"]``).
    warnings: list[str] = field(default_factory=list)


#: A joint name's prefix ends with one of these (``robot0:``, ``left_``, ``arm/``).
_PREFIX_ENDS = "_:/.-"


def resolve_joint_name(name: str, names: set[str] | list[str], what: str,
                       follower: str | None = None) -> tuple[str | None, str | None]:
    """A joint named in a mimic tag, as a joint of the file: ``(joint, warning)``.

    Vendor files prefix their joints (``robotiq_finger_joint``) and leave mimic tags unprefixed
    (``finger_joint``). A missing name is read as the one joint whose name ends with it after a prefix
    separator (``_:/.-``), with a warning. With several such joints (a robot with two hands:
    ``Left_index_q1``, ``Right_index_q1``) the one whose prefix the ``follower`` joint's name also starts
    with is taken, when exactly one does; otherwise it is refused, naming them. With none it is ignored,
    with a warning (``joint`` is None).
    """
    if name in names:
        return name, None
    matches = sorted(n for n in names if len(n) > len(name) and n.endswith(name)
                     and n[-len(name) - 1] in _PREFIX_ENDS)
    if len(matches) > 1 and follower is not None:
        mine = [n for n in matches if follower.startswith(n[:-len(name)])]
        matches = mine if len(mine) == 1 else matches
    if len(matches) == 1:
        return matches[0], f"{what} names joint {name!r}, which does not exist; read as {matches[0]!r}"
    if matches:
        raise HandFormatError(f"{what} names joint {name!r}, which does not exist, and {len(matches)} joints end "
                              f"with that name ({', '.join(matches)}): name one of them in the file or in "
                              "options.couplings")
    return None, f"{what} names joint {name!r}, which does not exist: the coupling is ignored"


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
    from unigrasp.hands.upload.meshes import load_mesh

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


def _yourdfpy_geometry(el: etree._Element, link: str, bundle: Bundle, collision: bool) -> Geometry:
    """A ``<collision>``/``<visual>`` read by yourdfpy's element parser, checked here (finite numbers, the
    right counts) and its mesh file resolved through the bundle (our confined filename handler) and
    loaded with the mesh caps. yourdfpy never sees text or files: only this element, which passed the
    hardened XML gate."""
    from yourdfpy import URDF

    from unigrasp.hands.upload.meshes import load_mesh

    what = f"link {link!r} {'collision' if collision else 'visual'}"
    g = el.find("geometry")
    if g is None or len(g) == 0:
        raise HandFormatError(f"{what} has no <geometry>")
    if g[0].tag not in ("box", "cylinder", "sphere", "mesh"):
        raise HandFormatError(f"{what}: unsupported geometry <{g[0].tag}>; use box, cylinder, sphere or mesh")
    try:
        item = URDF._parse_collision(el) if collision else URDF._parse_visual(el)
    except (ValueError, KeyError, TypeError, IndexError, AttributeError) as e:
        raise HandFormatError(f"{what}: malformed geometry or origin ({e})") from None
    T = np.eye(4) if item.origin is None else np.asarray(item.origin, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise HandFormatError(f"{what} origin: expected finite xyz and rpy (3 numbers each)")
    geom = item.geometry

    def numbers(v: object, n: int, name: str) -> tuple[float, ...]:
        a = np.atleast_1d(np.asarray(v, dtype=float))
        if a.size == 1 and n > 1:
            a = np.full(n, a[0])
        if a.size != n or not np.all(np.isfinite(a)):
            raise HandFormatError(f"{what} {name}: expected {n} finite numbers, got {v!r}")
        return tuple(float(x) for x in a)

    if geom.box is not None:
        return Geometry("box", T, numbers(geom.box.size, 3, "box size"), None, collision)
    if geom.cylinder is not None:
        size = numbers(geom.cylinder.radius, 1, "cylinder radius") + numbers(geom.cylinder.length, 1,
                                                                           "cylinder length")
        return Geometry("cylinder", T, size, None, collision)
    if geom.sphere is not None:
        return Geometry("sphere", T, numbers(geom.sphere.radius, 1, "sphere radius"), None, collision)
    assert geom.mesh is not None
    if not geom.mesh.filename:
        raise HandFormatError(f"{what} <mesh> has no filename")
    scale = numbers(1.0 if geom.mesh.scale is None else geom.mesh.scale, 3, "mesh scale")
    mesh = load_mesh(bundle.resolve(geom.mesh.filename), bundle.limits, scale=scale)
    return Geometry("mesh", T, (), mesh, collision)


def _link_geometry(el: etree._Element, link: str, bundle: Bundle, collision: bool) -> Geometry | None:
    """One shape: yourdfpy reads the URDF shapes; ``<capsule>`` (not URDF, but written by some
    exporters, and refused by yourdfpy) is read by our own parser."""
    g = el.find("geometry")
    if g is not None and len(g) and g[0].tag == "capsule":
        return _urdf_geometry(el, link, bundle, collision)
    return _yourdfpy_geometry(el, link, bundle, collision)


def parse_urdf(bundle: Bundle) -> Description:
    """Read a URDF bundle: links' geometry, mimic couplings, and the root link.

    Shapes and mimic tags are read by yourdfpy's element parsers (DESIGN section 3) on the tree of the
    hardened XML gate; what yourdfpy does not do is ours: the root link, capsules, checks with messages
    that name the field, mimic names resolved by suffix, and mesh files resolved inside the bundle.
    """
    from yourdfpy import URDF

    from unigrasp.hands.upload.xml_safety import parse_xml

    root = parse_xml(bundle.text)
    links = {el.get("name"): el for el in root.findall("link")}
    if not links:
        raise HandFormatError("the URDF has no <link>")
    geometry: dict[str, list[Geometry]] = {}
    for name, el in links.items():
        # The loader uses collision geometry, else visual: visual meshes (often the high-poly ones) are
        # read only for links without collision geometry.
        geoms = [_link_geometry(c, name, bundle, True) for c in el.findall("collision")]
        if not geoms:
            geoms = [_link_geometry(v, name, bundle, False) for v in el.findall("visual")]
        geometry[name] = [g for g in geoms if g is not None]
    joints = root.findall("joint")
    names = {j.get("name") for j in joints}
    children = {j.find("child").get("link") for j in joints if j.find("child") is not None}
    roots = [n for n in links if n not in children]
    if len(roots) != 1:
        raise HandFormatError(f"the URDF must have exactly one root link, found {roots}")
    couplings: dict[str, tuple[str, float, float]] = {}
    types: dict[str, str] = {}
    warnings: list[str] = []
    for j in joints:
        jname = j.get("name")
        types[jname] = j.get("type", "")
        m = j.find("mimic")
        if m is None or types[jname] == "fixed":
            continue
        try:
            mimic = URDF._parse_mimic(m)
            mult, off = float(mimic.multiplier), float(mimic.offset)
        except (ValueError, TypeError) as e:
            raise HandFormatError(f"joint {jname} mimic: multiplier and offset must be numbers ({e})") from None
        if not (np.isfinite(mult) and np.isfinite(off)):
            raise HandFormatError(f"joint {jname} mimic: multiplier and offset must be finite")
        leader, warning = resolve_joint_name(mimic.joint or "", names, f"the mimic tag of joint {jname}", jname)
        if warning:
            log.warning("%s", warning)
            warnings.append(warning)
        if leader is None:
            continue
        couplings[jname] = (leader, mult, off)
    return Description(bundle.text, "urdf", roots[0], geometry, couplings, types, warnings=warnings)


# ------------------------------------------------------------------------- MJCF
_MJ_SPHERE, _MJ_CAPSULE, _MJ_ELLIPSOID, _MJ_CYLINDER, _MJ_BOX, _MJ_MESH = 2, 3, 4, 5, 6, 7
_MJ_FREE, _MJ_BALL, _MJ_SLIDE, _MJ_HINGE = 0, 1, 2, 3
_MJ_EQ_JOINT = 2


def format_floats(v: np.ndarray | tuple[float, ...]) -> str:
    """Numbers as an XML attribute value, space-separated, with every digit a float64 round-trips."""
    return " ".join(f"{float(x):.17g}" for x in v)


def parse_floats(text: str | None, default: str) -> np.ndarray:
    """An XML attribute's space-separated numbers (``default`` when the attribute is absent or empty)."""
    return np.array([float(v) for v in (text or default).split()])


def _urdf_joint(name: str, jtype: str, parent: str, child: str, T: np.ndarray, axis: np.ndarray | None = None,
                limits: tuple[float, float] | None = None) -> str:
    s = f'  <joint name="{name}" type="{jtype}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    s += f'    <origin xyz="{format_floats(T[:3, 3])}" rpy="{format_floats(matrix_rpy(T[:3, :3]))}"/>\n'
    if axis is not None:
        s += f'    <axis xyz="{format_floats(axis)}"/>\n'
    if limits is not None:
        s += f'    <limit lower="{limits[0]:.17g}" upper="{limits[1]:.17g}" effort="10" velocity="1"/>\n'
    return s + "  </joint>\n"


def _urdf_link(name: str) -> str:
    # Pinocchio needs a mass to keep a link; the inertia does not matter for kinematics.
    return (f'  <link name="{name}"><inertial><mass value="0.01"/>'
            '<inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial></link>\n')


#: Nesting depth of MJCF includes we follow.
MAX_INCLUDE_DEPTH = 8


def _flatten_mjcf(bundle: Bundle) -> tuple[str, dict[str, bytes]]:
    """The MJCF as one document for MuJoCo, and the files it needs, all read through the bundle.

    Includes are inlined (MuJoCo semantics: the included root's children replace the element; paths
    relative to the main file's folder). Every mesh / height-field / skin file gets a unique flat
    name in the asset table, because MuJoCo's asset table keys on the bare file name, so two
    ``tip.stl`` in different folders would collide; the compiler's meshdir/assetdir/texturedir are
    then removed. Textures are dropped (they do not change geometry). Mesh caps are checked on the
    file headers before MuJoCo parses them.
    """
    from unigrasp.hands.upload.bundle import strip_path
    from unigrasp.hands.upload.meshes import check_mesh_bytes
    from unigrasp.hands.upload.xml_safety import check_xml, parse_xml

    model_dir = bundle.description.parent
    root = parse_xml(bundle.text)

    def inline(el: etree._Element, depth: int) -> None:
        for inc in list(el.iter("include")):
            if depth >= MAX_INCLUDE_DEPTH:
                raise HandFormatError(f"MJCF includes nest deeper than {MAX_INCLUDE_DEPTH} levels")
            ref = inc.get("file")
            if not ref:
                raise HandFormatError("an MJCF <include> has no file")
            sub = parse_xml(check_xml(bundle.resolve(ref, model_dir).read_bytes(), what=f"included file {ref}"))
            inline(sub, depth + 1)
            parent = inc.getparent()
            at = parent.index(inc)
            for k, child in enumerate(list(sub)):
                parent.insert(at + k, child)
            parent.remove(inc)

    inline(root, 0)
    if next(root.iter("model"), None) is not None:
        raise HandFormatError("MJCF <model> assets (attach) are not supported: inline the sub-model")
    dirs: dict[str, str] = {}
    strip = False
    for comp in root.iter("compiler"):
        for key in ("meshdir", "assetdir", "texturedir"):
            if comp.get(key) is not None:
                dirs[key] = comp.attrib.pop(key)
        if comp.get("strippath") is not None:
            strip = comp.attrib.pop("strippath").strip().lower() == "true"
    mesh_dir = dirs.get("meshdir", dirs.get("assetdir"))
    mesh_base = bundle.resolve_dir(mesh_dir, model_dir) if mesh_dir else model_dir
    assets: dict[str, bytes] = {}
    for el in root.iter("mesh", "hfield", "skin"):
        ref = el.get("file")
        if not ref:
            continue
        data = bundle.resolve(strip_path(ref) if strip else ref, mesh_base).read_bytes()
        if el.tag == "mesh":
            check_mesh_bytes(ref, data, bundle.limits)
        name = f"asset{len(assets):04d}{os.path.splitext(ref)[1].lower()}"
        assets[name] = data
        el.set("file", name)
    for tex in list(root.iter("texture")):
        tex.getparent().remove(tex)
    for mat in root.iter("material"):
        mat.attrib.pop("texture", None)
    return etree.tostring(root, encoding="unicode"), assets


def parse_mjcf(bundle: Bundle) -> Description:
    """Compile an MJCF with MuJoCo (files from the bundle only) and express it as URDF + geometry."""
    try:
        import mujoco
    except ImportError:
        raise UnsupportedFormatError(
            "MJCF hands are compiled by MuJoCo, which this installation lacks: pip install 'unigrasp[mjcf]' "
            "(or send the hand as URDF)") from None

    text, assets = _flatten_mjcf(bundle)
    try:
        m = mujoco.MjModel.from_xml_string(text, assets)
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
    chain_top: dict[str, str] = {}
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
            # MuJoCo moves the body by (q - ref), ref = qpos0: fold -ref into the joint origin so the
            # URDF joint value equals MuJoCo's qpos.
            ref = float(m.qpos0[m.jnt_qposadr[j]])
            axis = np.asarray(m.jnt_axis[j], dtype=float)
            T = T @ homogeneous(np.eye(3), c) @ (homogeneous(axis_angle_matrix(axis, -ref), np.zeros(3))
                                                 if jt == _MJ_HINGE else homogeneous(np.eye(3), -ref * axis))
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
            chain_top.setdefault(body_names[i], link)
            parts.append(_urdf_link(link))
            lim = rng if utype != "continuous" else None
            parts.append(_urdf_joint(jname, utype, prev, link, T, m.jnt_axis[j], lim))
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
    warnings: list[str] = []
    for k in range(m.neq):
        if int(m.eq_type[k]) != _MJ_EQ_JOINT or not m.eq_active0[k] or m.eq_obj2id[k] < 0:
            continue
        follower, leader = m.joint(int(m.eq_obj1id[k])).name, m.joint(int(m.eq_obj2id[k])).name
        c0, c1 = float(m.eq_data[k][0]), float(m.eq_data[k][1])
        if np.any(np.abs(m.eq_data[k][2:5]) > 1e-12):
            warnings.append(f"joint equality {follower} -> {leader} is nonlinear; only its linear part is kept")
            log.warning("%s", warnings[-1])
        # MuJoCo: y - y0 = c0 + c1 (x - x0), with y0, x0 the joints' qpos0.
        y0 = float(m.qpos0[m.jnt_qposadr[int(m.eq_obj1id[k])]])
        x0 = float(m.qpos0[m.jnt_qposadr[int(m.eq_obj2id[k])]])
        couplings[follower] = (leader, c1, c0 + y0 - c1 * x0)
    return Description("".join(parts), "mjcf", root_link, geometry, couplings, types, chain_top, warnings)


def parse_description(bundle: Bundle) -> Description:
    """Dispatch on the bundle's format."""
    if bundle.format == "urdf":
        return parse_urdf(bundle)
    if bundle.format == "mjcf":
        return parse_mjcf(bundle)
    raise HandFormatError(f"unknown hand format {bundle.format!r}")

