"""SDF -> URDF text, for the hands pybullet ships only as SDF (the WSG-50)."""

from __future__ import annotations

import numpy as np
from lxml import etree

from unigrasp.geometry import matrix_rpy, rpy_matrix
from unigrasp.hands.model.description import format_floats, parse_floats
from unigrasp.hands.upload.xml_safety import parse_xml


def _pose(el: etree._Element | None) -> np.ndarray:
    """(4, 4) of an SDF ``<pose>x y z roll pitch yaw</pose>`` child (identity when absent)."""
    T = np.eye(4)
    p = el.find("pose") if el is not None else None
    if p is not None and (p.text or "").strip():
        v = parse_floats(p.text, "")
        T[:3, :3], T[:3, 3] = rpy_matrix(v[3:6]), v[:3]
    return T


def _origin(T: np.ndarray) -> str:
    return f'<origin xyz="{format_floats(T[:3, 3])}" rpy="{format_floats(matrix_rpy(T[:3, :3]))}"/>'


def _sdf_geometry(g: etree._Element) -> str | None:
    shape = g.find("geometry")
    if shape is None or len(shape) == 0:
        return None
    s = shape[0]
    if s.tag == "box":
        return f'<box size="{format_floats(parse_floats(s.findtext("size"), ""))}"/>'
    if s.tag == "sphere":
        return f'<sphere radius="{float(s.findtext("radius") or "nan"):.12g}"/>'
    if s.tag == "cylinder":
        r, h = float(s.findtext("radius") or "nan"), float(s.findtext("length") or "nan")
        return f'<cylinder radius="{r:.12g}" length="{h:.12g}"/>'
    if s.tag == "mesh":
        scale = parse_floats(s.findtext("scale"), "1 1 1")
        return f'<mesh filename="{(s.findtext("uri") or "").strip()}" scale="{format_floats(scale)}"/>'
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
            a = parse_floats(ax.findtext("xyz"), "0 0 1")
            if (ax.findtext("use_parent_model_frame") or "0").strip() in ("1", "true"):
                a = X[child][:3, :3].T @ a
            s.append(f'    <axis xyz="{format_floats(a)}"/>')
            lim = ax.find("limit")
            if lim is not None and jtype != "continuous":
                s.append(f'    <limit lower="{float(lim.findtext("lower") or "0"):.12g}" '
                         f'upper="{float(lim.findtext("upper") or "0"):.12g}" '
                         f'effort="{float(lim.findtext("effort") or "1"):.6g}" '
                         f'velocity="{float(lim.findtext("velocity") or "1"):.6g}"/>')
        out += [*s, "  </joint>"]
    out.append("</robot>")
    return "\n".join(out) + "\n"
