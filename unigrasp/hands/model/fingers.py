"""Which chains are fingers and which link of each presses (rule in docs/design-notes.md)."""

from __future__ import annotations

import numpy as np
import trimesh
from lxml import etree
from scipy.spatial import cKDTree

from unigrasp.constants import HAND_SEED, MAX_FINGERS
from unigrasp.errors import HandFormatError
from unigrasp.hands.model.kinematics import KinematicTree


def _link_area(mesh: trimesh.Trimesh | None) -> float:
    return 0.0 if mesh is None else float(mesh.area)


#: Two links closer than this (surface samples) at the central configuration are pinned together.
PIN_TOL_M = 0.003
#: Surface samples per link for the pin test (bounded whatever the mesh size).
PIN_SAMPLES = 1024
#: A link whose geometry fits in a box this wide on every side is a marker (a simulator's stand-in for a
#: motor or a frame: TIAGo's Hey5 hand puts a 1 mm sphere on each actuated joint's link), not a fingertip.
MARKER_EXTENT_M = 0.004


def _samples(mesh: trimesh.Trimesh, R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(PIN_SAMPLES, 3) seeded area-weighted surface samples of a link mesh, posed by (R, p)."""
    pts, _ = trimesh.sample.sample_surface(mesh, PIN_SAMPLES, seed=HAND_SEED)
    return np.asarray(pts) @ R.T + p


def linkage_links(tree: KinematicTree, meshes: dict[str, trimesh.Trimesh],
                  chains: list[tuple[str, tuple[str, ...]]]) -> set[str]:
    """Leaf links that close a linkage rather than press: the inner knuckles of a 4-bar finger.

    A leaf chain K is one when (1) every joint of its own (not shared with the chain F below) is a mimic
    follower, so it adds no motion of its own; (2) another leaf chain F is driven by the same independent
    joints and is longer (F's tip is distal, K's is not); and (3) K's leaf is pinned to a link of F's own
    part: within PIN_TOL_M of it at the central configuration (the loop closure URDF cannot write).
    """
    driven = {name: frozenset(np.flatnonzero(np.abs(tree.A[i]) > 0).tolist())
              for i, name in enumerate(tree.joint_names)}
    followers = set(tree.joint_names) - set(tree.independent)
    x0 = 0.5 * (tree.lower + tree.upper)
    R, p = tree.link_poses(x0[None])
    out: set[str] = set()
    for tip_k, ck in chains:
        for tip_f, cf in chains:
            own = [j for j in ck if j not in cf]
            own_f = [j for j in cf if j not in ck]
            if tip_f == tip_k or len(cf) <= len(ck) or not own or not set(own) <= followers:
                continue
            if not frozenset().union(*(driven[j] for j in own)) <= frozenset().union(*(driven[j] for j in cf)):
                continue
            f_links = [n for n, lj in zip(tree.link_names, tree.link_joint, strict=True)
                       if lj >= 0 and tree.joint_names[lj] in own_f and n in meshes]
            if tip_k not in meshes or not f_links:
                continue
            ik = tree.link_index(tip_k)
            pk = _samples(meshes[tip_k], R[0, ik], p[0, ik])
            for n in f_links:
                i = tree.link_index(n)
                if cKDTree(_samples(meshes[n], R[0, i], p[0, i])).query(pk)[0].min() < PIN_TOL_M:
                    out.add(tip_k)
                    break
    return out


def _is_marker(mesh: trimesh.Trimesh) -> bool:
    return bool(np.all(mesh.extents < MARKER_EXTENT_M))


def find_fingers(tree: KinematicTree, meshes: dict[str, trimesh.Trimesh], depth: dict[str, int],
                 chosen: tuple[str, ...] | None,
                 warnings: list[str] | None = None) -> list[tuple[str, tuple[str, ...]]]:
    """Fingers as (tip link, movable joints root->tip).

    Automatic rule (docs/design-notes.md): one finger per leaf of the movable-joint tree, its tip the
    deepest link moved by that joint carrying geometry larger than a marker (:data:`MARKER_EXTENT_M`),
    except leaves that close a linkage (:func:`linkage_links`). A leaf whose links carry only markers is no
    finger (said in ``warnings``). ``chosen`` names tip links (any link moved by a joint) in order.
    """
    def chain(j: int) -> tuple[str, ...]:
        mask = tree.ancestors(j)
        return tuple(n for n, m in zip(tree.joint_names, mask, strict=True) if m)

    if chosen:
        out = []
        for link in chosen:
            i = tree.link_index(link)
            out.append((link, chain(int(tree.link_joint[i]))))
        return out
    has_child = np.zeros(tree.n, dtype=bool)
    has_child[tree.parent[tree.parent >= 0]] = True
    out = []
    for j in np.flatnonzero(~has_child):
        moved = [n for n, lj in zip(tree.link_names, tree.link_joint, strict=True) if lj == j and n in meshes]
        markers = [n for n in moved if _is_marker(meshes[n])]
        if markers and len(markers) == len(moved) and warnings is not None:
            warnings.append(f"joint {tree.joint_names[j]!r} moves only marker geometry (links {markers}, under "
                            f"{MARKER_EXTENT_M * 1e3:.0f} mm on every side): not a finger")
        moved = [n for n in moved if n not in markers]
        if not moved:
            continue
        tip = max(moved, key=lambda n: (depth.get(n, 0), _link_area(meshes.get(n))))
        out.append((tip, chain(int(j))))
    closing = linkage_links(tree, meshes, out) if len(out) > 2 else set()
    out = [(t, c) for t, c in out if t not in closing]
    if len(out) > MAX_FINGERS:
        raise HandFormatError(
            f"this hand has {len(out)} finger chains ({[t for t, _ in out]}); name at most {MAX_FINGERS} "
            "fingertip links in options.fingers"
        )
    return out


def link_depths(urdf: str) -> dict[str, int]:
    root = etree.fromstring(urdf.encode())
    parent = {j.find("child").get("link"): j.find("parent").get("link") for j in root.findall("joint")}
    depth: dict[str, int] = {}

    def d(link: str) -> int:
        if link not in depth:
            depth[link] = 0 if link not in parent else d(parent[link]) + 1
        return depth[link]

    for el in root.findall("link"):
        d(el.get("name"))
    return depth
