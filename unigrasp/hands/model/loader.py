"""Load a hand from a bundle: cut it out of an arm, lock or drop parts, find its fingers and tip frames.

Pipeline: bundle -> :func:`parse_description` (URDF text + geometry + couplings, for URDF and MJCF
alike) -> edits of the URDF tree (``root_link`` subtree, ``drop_links``, ``lock_joints``) ->
pinocchio model -> :func:`compile_tree` -> fingers, contact frames -> :class:`Hand`.

Couplings: URDF ``<mimic>`` tags and MJCF joint equalities are read by the parser; tags naming a
joint that does not exist are dropped with a warning (vendor files do this); ``options.couplings``
adds to or overrides them. We build pinocchio without its own mimic handling and apply the
couplings as ``q = A x + b`` in :class:`KinematicTree`; the tests check the result against
pinocchio's mimic model where pinocchio accepts the file.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pinocchio as pin
import trimesh

from unigrasp.errors import HandFormatError
from unigrasp.hands.model.description import Description, parse_description
from unigrasp.hands.model.edits import edit_tree, resolve_couplings
from unigrasp.hands.model.fingers import MARKER_EXTENT_M, find_fingers, link_depths
from unigrasp.hands.model.hand import Finger, Hand, JointInfo
from unigrasp.hands.model.kinematics import compile_tree
from unigrasp.hands.model.options import HandOptions
from unigrasp.hands.model.pads import default_contact_frames
from unigrasp.hands.upload.bundle import Bundle, open_bundle
from unigrasp.hands.upload.limits import BundleLimits

log = logging.getLogger(__name__)


def _build_model(urdf: str) -> pin.Model:
    try:
        return pin.buildModelFromXML(urdf)
    except (RuntimeError, ValueError) as e:
        raise HandFormatError(f"pinocchio could not read the hand description: {e}") from None


def _link_meshes(desc: Description, keep: set[str]) -> dict[str, trimesh.Trimesh]:
    out: dict[str, trimesh.Trimesh] = {}
    for link, geoms in desc.geometry.items():
        if link not in keep or not geoms:
            continue
        chosen = [g for g in geoms if g.collision] or [g for g in geoms if not g.collision]
        parts = [mesh for mesh in (g.to_trimesh() for g in chosen) if len(mesh.faces)]
        if parts:
            out[link] = trimesh.util.concatenate(parts) if len(parts) > 1 else parts[0]  # type: ignore[assignment]
    return out


def load_hand(
    source: Bundle | Path | str | bytes,
    options: HandOptions | None = None,
    *,
    filename: str | None = None,
    limits: BundleLimits | None = None,
) -> Hand:
    """Load a hand from a bundle, a file path (URDF, MJCF, .zip, .tar.gz) or uploaded bytes."""
    options = options or HandOptions()
    if isinstance(source, Bundle):
        return _load(source, options)
    with open_bundle(Path(source) if isinstance(source, str) else source, filename, limits=limits) as bundle:
        return _load(bundle, options)


def _load(bundle: Bundle, options: HandOptions) -> Hand:
    desc = parse_description(bundle)
    root_link = options.root_link or desc.root_link
    urdf, keep = edit_tree(desc, root_link, tuple(options.drop_links), dict(options.lock_joints))
    model = _build_model(urdf)
    movable = {model.names[i] for i in range(1, model.njoints)}
    raw = dict(desc.couplings)
    for f, c in options.couplings.items():
        if f not in movable or c[0] not in movable:
            raise HandFormatError(f"coupling {f} -> {c[0]} names a joint that is not movable in this hand")
        raw[f] = (str(c[0]), float(c[1]), float(c[2]))
    warnings = list(desc.warnings)
    couplings = resolve_couplings(raw, movable, warnings)
    tree = compile_tree(model, root_link, couplings, warnings=warnings)
    meshes = _link_meshes(desc, keep)
    if not meshes:
        raise HandFormatError("the hand has no collision or visual geometry")
    depth = link_depths(urdf)
    fingers = find_fingers(tree, meshes, depth, options.fingers, warnings)
    if len(fingers) < 2:
        raise HandFormatError(
            f"a hand needs at least 2 contact fingers (chains of movable joints ending in a link with "
            f"geometry wider than {MARKER_EXTENT_M * 1e3:.0f} mm); found {len(fingers)}: check joint types and "
            "that fingertip links have geometry, or name the fingertip links in options.fingers"
        )
    tips = [t for t, _ in fingers]
    missing = [t for t in tips if t not in meshes and t not in options.contact_frames]
    if missing:
        raise HandFormatError(f"fingertip links {missing} have no geometry: give them contact_frames")
    x0 = 0.5 * (tree.lower + tree.upper)
    auto_tips = [t for t in tips if t in meshes]
    offsets = np.zeros((len(tips), 3))
    normals = np.zeros((len(tips), 3))
    if auto_tips:
        o, n = default_contact_frames(tree, meshes, auto_tips, x0)
        for k, t in enumerate(auto_tips):
            offsets[tips.index(t)], normals[tips.index(t)] = o[k], n[k]
    for link, spec in options.contact_frames.items():
        if link not in tips:
            raise HandFormatError(f"contact_frames names {link!r}, which is not a fingertip link ({tips})")
        nrm = np.asarray(spec.normal, dtype=float)
        if not np.all(np.isfinite(nrm)) or np.linalg.norm(nrm) < 1e-9:
            raise HandFormatError(f"contact_frames[{link!r}].normal must be a non-zero vector")
        offsets[tips.index(link)] = spec.offset
        normals[tips.index(link)] = nrm / np.linalg.norm(nrm)
    names = list(options.finger_names) if options.finger_names else tips
    if len(names) != len(fingers):
        raise HandFormatError(f"finger_names has {len(names)} names for {len(fingers)} fingers")
    joint_types = desc.joint_types
    jinfo = []
    for i, j in enumerate(tree.joint_names):
        jtype = joint_types.get(j) or ("prismatic" if tree.prismatic[i] else "revolute")
        if j in couplings:
            leader, mult, off = couplings[j]
            k = tree.independent.index(leader)
            lo, hi = sorted((mult * float(tree.lower[k]) + off, mult * float(tree.upper[k]) + off))
            jinfo.append(JointInfo(j, jtype, lo, hi, (leader, mult, off)))
        else:
            k = tree.independent.index(j)
            jinfo.append(JointInfo(j, jtype, float(tree.lower[k]), float(tree.upper[k]), None))
    return Hand(
        name=options.name or bundle.description.stem,
        format=desc.format,
        tree=tree,
        fingers=[Finger(nm, t, ch) for nm, (t, ch) in zip(names, fingers, strict=True)],
        tip_links=np.array([tree.link_index(t) for t in tips]),
        tip_offsets=offsets,
        tip_normals=normals,
        link_meshes=meshes,
        joints=jinfo,
        palm_link=root_link,
        urdf=urdf,
        info={"warnings": warnings},
    )
