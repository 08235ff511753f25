"""Edits of the URDF tree before the model is built: the ``root_link`` cut, link drops, joint locks, and
the couplings that survive them."""

from __future__ import annotations

import logging

import numpy as np
from lxml import etree

from unigrasp.errors import HandFormatError
from unigrasp.geometry import axis_angle_matrix, homogeneous, matrix_rpy, rpy_matrix
from unigrasp.hands.model.description import Description, format_floats

log = logging.getLogger(__name__)


def _joint_motion(j: etree._Element, value: float) -> np.ndarray:
    """(4, 4) motion of a URDF joint element at ``value`` (rotation about, or travel along, its axis)."""
    axis_el = j.find("axis")
    axis = np.array([float(v) for v in axis_el.get("xyz", "1 0 0").split()]) if axis_el is not None else (
        np.array([1.0, 0.0, 0.0])
    )
    axis = axis / np.linalg.norm(axis)
    if j.get("type") == "prismatic":
        return homogeneous(np.eye(3), axis * value)
    return homogeneous(axis_angle_matrix(axis, value), np.zeros(3))


def _set_origin(j: etree._Element, T: np.ndarray) -> None:
    o = j.find("origin")
    if o is None:
        o = etree.SubElement(j, "origin")
    o.set("xyz", format_floats(T[:3, 3]))
    o.set("rpy", format_floats(matrix_rpy(T[:3, :3])))


def edit_tree(
    desc: Description, root_link: str, drop_links: tuple[str, ...], lock: dict[str, float]
) -> tuple[str, set[str]]:
    """Apply the subtree cut, link drops and joint locks to the URDF text.

    Returns the new URDF text and the set of links kept.
    """
    root = etree.fromstring(desc.urdf.encode())
    links = {el.get("name"): el for el in root.findall("link")}
    joints = root.findall("joint")
    if root_link not in links:
        raise HandFormatError(f"root_link {root_link!r} is not a link of this hand; links are {sorted(links)}")
    for name in drop_links:
        if name not in links:
            raise HandFormatError(f"drop_links names {name!r}, which is not a link")
    drop_links = tuple(desc.chain_top.get(name, name) for name in drop_links)
    children: dict[str, list[etree._Element]] = {}
    for j in joints:
        children.setdefault(j.find("parent").get("link"), []).append(j)
    keep: set[str] = set()
    stack = [root_link]
    while stack:
        link = stack.pop()
        if link in drop_links:
            continue
        keep.add(link)
        stack += [j.find("child").get("link") for j in children.get(link, [])]
    jnames = {j.get("name"): j for j in joints}
    for name in lock:
        if name not in jnames:
            raise HandFormatError(f"lock_joints names {name!r}, which is not a joint")
    for j in joints:
        if j.find("parent").get("link") not in keep or j.find("child").get("link") not in keep:
            root.remove(j)
            continue
        if j.get("name") in lock and j.get("type") != "fixed":
            o = j.find("origin")
            rpy = np.array([float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()])
            xyz = np.array([float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()])
            T = homogeneous(rpy_matrix(rpy), xyz)
            _set_origin(j, T @ _joint_motion(j, lock[j.get("name")]))
            j.set("type", "fixed")
            for tag in ("axis", "limit", "mimic", "dynamics", "safety_controller"):
                for el in j.findall(tag):
                    j.remove(el)
    for name, el in links.items():
        if name not in keep:
            root.remove(el)
    return etree.tostring(root, encoding="unicode"), keep


Coupling = tuple[str, float, float]


def resolve_couplings(raw: dict[str, Coupling], movable: set[str], warnings: list[str]) -> dict[str, Coupling]:
    """Drop couplings to joints that the cut, drops or locks removed (appending a warning), and flatten
    chains f -> l -> m into f -> m."""
    out = {}
    for f, (leader, m, o) in raw.items():
        if f not in movable:
            continue
        if leader not in movable:
            warnings.append(f"coupling {f} -> {leader} dropped: {leader} is not a movable joint of this hand "
                            f"(cut, dropped or locked); {f} moves on its own")
            log.warning("%s", warnings[-1])
            continue
        seen = {f}
        while leader in raw and raw[leader][0] in movable:
            if leader in seen:
                raise HandFormatError(f"mimic joints form a cycle through {leader}")
            seen.add(leader)
            l2, m2, o2 = raw[leader]
            leader, m, o = l2, m * m2, m * o2 + o
        if leader == f:
            raise HandFormatError(f"joint {f} mimics itself")
        out[f] = (leader, m, o)
    return out
