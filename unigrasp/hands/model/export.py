"""Write a loaded hand back out: the URDF the loader built, its meshes, and the options that reload it.

A :class:`Hand` may come from an MJCF file (compiled by MuJoCo), from an arm cut at a link, with links
dropped, joints locked and couplings added by options. :func:`export_hand` writes what the loader
actually built as a self-contained URDF bundle that pinocchio, yourdfpy and :func:`load_hand` read:

- ``hand.urdf``: the loader's URDF tree (:attr:`Hand.urdf`: names, origins, axes, limits as built), each
  link's inertial kept, every ``<mimic>`` rewritten from the hand's couplings (the file's, the options',
  chains flattened, tags naming missing joints gone), and each link's geometry replaced by one mesh;
- ``meshes/<link>.stl``: the link's mesh as the hand uses it (collision geometry, else visual; primitives
  tessellated), in the link frame. STL stores float32: vertices move by at most ~1e-7 relative.

:func:`export_options` is the API ``options`` object (API.md) that makes the reload the same hand: the
fingers as tip links in contact order and every contact frame. Finger display names ("thumb") are not
part of API options: on reload the fingers are named by their tip links.
"""

from __future__ import annotations

import io
import json
import re
import zipfile
from collections.abc import Mapping
from pathlib import Path

from lxml import etree

from unigrasp.hands.model.hand import Hand

#: Names of the files inside an exported bundle.
URDF_NAME = "hand.urdf"
MESH_DIR = "meshes"
OPTIONS_NAME = "options.json"

#: Link elements kept from the loader's URDF (geometry is rewritten, everything else is dropped).
_KEEP_IN_LINK = ("inertial",)
#: Written where a link has no inertial: pinocchio keeps a link only when it has a mass.
_NOMINAL_INERTIAL = ('<inertial><mass value="0.01"/>'
                     '<inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial>')
_UNSAFE_CHARS = re.compile(r"[^A-Za-z0-9_.-]")


def _mesh_names(links: list[str]) -> dict[str, str]:
    """link -> ``meshes/<name>.stl`` with a file-system-safe, case-insensitively unique name."""
    out: dict[str, str] = {}
    used: set[str] = set()
    for link in links:
        base = _UNSAFE_CHARS.sub("_", link).strip(".") or "link"
        name, k = base, 1
        while name.casefold() in used:
            k += 1
            name = f"{base}_{k}"
        used.add(name.casefold())
        out[link] = f"{MESH_DIR}/{name}.stl"
    return out


def export_urdf(hand: Hand) -> tuple[str, dict[str, str]]:
    """The hand as URDF text and link -> relative mesh path of the links that carry geometry.

    Raises ValueError for a hand without :attr:`Hand.urdf` (one not built by the loader).
    """
    if not hand.urdf:
        raise ValueError(f"hand {hand.name!r} has no loader URDF to export (it was not built by load_hand)")
    src = etree.fromstring(hand.urdf.encode())
    meshes = _mesh_names([n for n in hand.tree.link_names if n in hand.link_meshes])
    mimic = {j.name: j.mimic for j in hand.joints}
    robot = etree.Element("robot", name=hand.name)
    for link in src.findall("link"):
        name = link.get("name")
        out = etree.SubElement(robot, "link", name=name)
        kept = [c for c in link if c.tag in _KEEP_IN_LINK]
        for c in kept:
            out.append(_copy(c))
        if not kept:
            out.append(etree.fromstring(_NOMINAL_INERTIAL))
        if name in meshes:
            for tag in ("visual", "collision"):
                g = etree.SubElement(etree.SubElement(out, tag), "geometry")
                etree.SubElement(g, "mesh", filename=meshes[name])
    for joint in src.findall("joint"):
        out = _copy(joint)
        for el in out.findall("mimic"):
            out.remove(el)
        m = mimic.get(out.get("name"))
        if m is not None:
            etree.SubElement(out, "mimic", joint=m[0], multiplier=f"{m[1]:.17g}", offset=f"{m[2]:.17g}")
        robot.append(out)
    etree.indent(robot, space="  ")
    text = '<?xml version="1.0"?>\n' + etree.tostring(robot, encoding="unicode") + "\n"
    return text, meshes


def _copy(el: etree._Element) -> etree._Element:
    """A deep copy without comments (they may hold text from the vendor file that means nothing here)."""
    c = etree.fromstring(etree.tostring(el))
    for com in c.xpath("//comment()"):
        parent = com.getparent()
        if parent is not None:
            parent.remove(com)
    return c


def export_hand(hand: Hand) -> dict[str, bytes]:
    """The hand as a self-contained URDF bundle: ``{relative path: bytes}`` (``hand.urdf``, ``meshes/*.stl``).

    Reloading it with :func:`export_options` (``load_hand(zip, HandOptions(fingers=..., contact_frames=...))``)
    gives the same kinematics (FK equal to round-off), fingers, joints, limits and couplings.
    """
    text, meshes = export_urdf(hand)
    files = {URDF_NAME: text.encode()}
    for link, rel in meshes.items():
        data = hand.link_meshes[link].export(file_type="stl")  # binary STL
        assert isinstance(data, bytes)
        files[rel] = data
    return files


def export_options(hand: Hand) -> dict[str, object]:
    """API.md ``options`` that reproduce the hand from :func:`export_hand`'s bundle:
    ``{"name", "fingers": [tip link, ...], "contact_frames": {link: {"offset": [3], "normal": [3]}}}``."""
    return {
        "name": hand.name,
        "fingers": [f.tip_link for f in hand.fingers],
        "contact_frames": {
            f.tip_link: {"offset": [float(v) for v in hand.tip_offsets[k]],
                         "normal": [float(v) for v in hand.tip_normals[k]]}
            for k, f in enumerate(hand.fingers)
        },
    }


def zip_files(files: Mapping[str, bytes]) -> bytes:
    """A .zip of relative path -> bytes (deflated, fixed timestamps and modes: the same files give the same bytes)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for rel, data in files.items():
            info = zipfile.ZipInfo(rel, date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, data)
    return buf.getvalue()


def export_zip(hand: Hand) -> bytes:
    """A .zip of :func:`export_hand`'s files (:func:`zip_files`: the same hand gives the same bytes)."""
    return zip_files(export_hand(hand))


def write_export(hand: Hand, out: Path) -> list[Path]:
    """Write the bundle to ``out`` and the options beside it; returns the paths written.

    ``x.zip``: the zip, and ``x.options.json`` next to it. ``x.urdf``: that file, ``meshes/`` and
    ``x.options.json`` in its folder. Anything else is a folder: ``hand.urdf``, ``meshes/``, ``options.json``.
    """
    out = Path(out)
    options = (json.dumps(export_options(hand), indent=2) + "\n").encode()
    if out.suffix.lower() == ".zip":
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(export_zip(hand))
        opts = out.with_name(out.stem + ".options.json")
        opts.write_bytes(options)
        return [out, opts]
    files = export_hand(hand)
    if out.suffix.lower() == ".urdf":
        folder = out.parent
        files = {out.name if rel == URDF_NAME else rel: data for rel, data in files.items()}
        files[out.stem + ".options.json"] = options
    else:
        folder = out
        files[OPTIONS_NAME] = options
    written = []
    for rel, data in files.items():
        path = folder / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
        written.append(path)
    return written

