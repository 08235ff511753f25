"""Hand-object and hand-table collision at IK solutions, batched.

Each hand link is a set of convex pieces (:mod:`unigrasp.grasp.convex`: exact hulls of its shapes, a
conservative decomposition where one hull is too coarse), as half-spaces ``n . p <= b`` in the link
frame. An object point collides with a piece when it lies deeper inside than the allowed tolerance:

- CONTACT_TOL_M (the paper's 5 mm) for a point within CONTACT_REGION_M of a finger's contact point (its
  pad point at the solution, or the given contacts), against the pieces of that finger's distal
  phalanx -- every link moved by the joint that moves the tip, so every shape of the tip link too: the
  pad presses on the surface by design, within the IK's 5 mm;
- LINK_TOL_M everywhere else (the cloud's noise), the rest of the distal phalanx included.

Depth inside a convex piece is exact: min over its planes of ``b - n . p``. Per link, a bounding-sphere
test keeps the (candidate, point) pairs that can collide; per piece, its bounding box rejects most of
those, and one matrix product against its planes decides the rest.

The support plane ``normal . p = offset`` (a table) must have every hull vertex of every piece on its
positive side, within LINK_TOL_M.

The same test serves the dataset labels, the evaluation and the service's IK filter.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from unigrasp.arrays import nonzero_2d
from unigrasp.constants import CONTACT_TOL_M
from unigrasp.geometry import unit_plane
from unigrasp.grasp.convex import convex_pieces
from unigrasp.hands.model.hand import Hand

#: Penetration allowed near a contact point, for the finger's distal phalanx (its pad is on the surface).
TIP_TOL_M = CONTACT_TOL_M
#: Radius of the region around each contact point where TIP_TOL_M applies.
CONTACT_REGION_M = 0.01
#: Penetration allowed everywhere else (the cloud's noise), and below the support plane.
LINK_TOL_M = 0.002
#: Above this fraction of (candidate, point) pairs near a link, all points go into its frame in one product.
DENSE_FRACTION = 0.1
#: Hull vertices per link in the support-plane test's first pass (HandCollisionModel.coarse).
COARSE_VERTICES = 64
#: Points tested against a piece's planes per matrix product (bounds the temporary memory).
CHUNK_POINTS = 8192


@dataclass
class HandCollisionModel:
    """Convex pieces of a hand, planes padded to a common count.

    groups : (G,) the links with pieces (indices into hand.tree.link_names), group_start : (G + 1,) their
    pieces group_start[g] : group_start[g + 1]; group_centre : (G, 3), group_radius : (G,) a bounding
    sphere of each link's pieces. Per piece:
    links : (S,) link index (into hand.tree.link_names) of each piece; finger : (S,) the finger whose
    distal phalanx the piece belongs to, -1 for none; planes : (S, F, 4) rows [n, b] with ``n . p <= b``
    inside (padding rows never bind); n_facets : (S,); verts : (V, 3) hull vertices of all pieces, piece s
    owning rows vert_start[s] : vert_start[s + 1]; centre : (S, 3), radius : (S,) bounding spheres;
    box : (S, 2, 3) bounding boxes; excess : (S,) how far a piece may reach outside its exact hull
    (planes reduced, see :mod:`unigrasp.grasp.convex`). Per link, for the support-plane test: coarse, rows
    coarse_start[g] : coarse_start[g + 1], at most COARSE_VERTICES of its pieces' hull vertices (farthest
    point sampled), every one of which lies within coarse_gap[g] of one of them. All in link frames.
    """

    groups: np.ndarray
    group_start: np.ndarray
    group_centre: np.ndarray
    group_radius: np.ndarray
    links: np.ndarray
    finger: np.ndarray
    planes: np.ndarray
    n_facets: np.ndarray
    verts: np.ndarray
    vert_start: np.ndarray
    centre: np.ndarray
    radius: np.ndarray
    box: np.ndarray
    excess: np.ndarray
    coarse: np.ndarray
    coarse_start: np.ndarray
    coarse_gap: np.ndarray


def distal_links(hand: Hand) -> dict[str, int]:
    """Link name -> finger index for the distal phalanges: every link moved by the joint that moves a tip
    (a tip link is often a small pad or sphere fixed on it) -- not the palm, for a fixed jaw."""
    out = {hand.tree.link_names[int(li)]: f for f, li in enumerate(hand.tip_links)}
    for f, li in enumerate(hand.tip_links):
        j = int(hand.tree.link_joint[int(li)])
        if j < 0:
            continue
        for name in hand.link_meshes:
            if int(hand.tree.link_joint[hand.tree.link_index(name)]) == j:
                out.setdefault(name, f)
    return out


def collision_model(hand: Hand) -> HandCollisionModel:
    """The hand's convex pieces, computed once per hand and cached on it."""
    cached = hand.info.get("collision_model")
    if isinstance(cached, HandCollisionModel):
        return cached
    distal = distal_links(hand)
    links, finger, pieces = [], [], []
    for name in hand.tree.link_names:
        if name not in hand.link_meshes:
            continue
        # Decomposition pieces overlap by the largest tolerance they are tested with (see convex.py).
        overlap = TIP_TOL_M if name in distal else LINK_TOL_M
        for piece in convex_pieces(hand.link_meshes[name], overlap):
            links.append(hand.tree.link_index(name))
            finger.append(distal.get(name, -1))
            pieces.append(piece)
    S = len(pieces)
    F = max([len(p.planes) for p in pieces] + [1])
    planes = np.zeros((S, F, 4))
    planes[:, :, 3] = 1e9  # padding: 0 . p <= 1e9 always holds
    for i, p in enumerate(pieces):
        planes[i, : len(p.planes)] = p.planes
    verts = [p.vertices for p in pieces]
    lo = np.array([v.min(0) for v in verts]).reshape(S, 3)
    hi = np.array([v.max(0) for v in verts]).reshape(S, 3)
    centre = (lo + hi) / 2
    groups, group_start = np.unique(np.array(links, dtype=int), return_index=True)  # pieces come link by link
    group_start = np.append(group_start, S)
    glo = np.array([lo[a:b].min(0) for a, b in pairwise(group_start)]).reshape(-1, 3)
    ghi = np.array([hi[a:b].max(0) for a, b in pairwise(group_start)]).reshape(-1, 3)
    gc = (glo + ghi) / 2
    grad = np.array([max(np.linalg.norm(verts[i] - gc[g], axis=1).max() for i in range(a, b))
                     for g, (a, b) in enumerate(pairwise(group_start))])
    model = HandCollisionModel(
        groups=groups, group_start=group_start, group_centre=gc, group_radius=grad,
        links=np.array(links, dtype=int), finger=np.array(finger, dtype=int), planes=planes,
        n_facets=np.array([len(p.planes) for p in pieces], dtype=int),
        verts=np.vstack(verts) if S else np.zeros((0, 3)),
        vert_start=np.concatenate([[0], np.cumsum([len(v) for v in verts])]).astype(int),
        centre=centre,
        radius=np.array([np.linalg.norm(v - c, axis=1).max() for v, c in zip(verts, centre, strict=True)]),
        box=np.stack([lo, hi], axis=1), excess=np.array([p.excess for p in pieces]),
        **_coarse_vertices(verts, group_start),
    )
    hand.info["collision_model"] = model
    return model


def _depth_beyond(q: np.ndarray, planes: np.ndarray, tol: np.ndarray) -> np.ndarray:
    """(M,) bool: points q (M, 3) deeper than tol (M,) inside the convex piece ``planes`` (F, 4)."""
    out = np.zeros(len(q), dtype=bool)
    for s in range(0, len(q), CHUNK_POINTS):
        outside = (q[s : s + CHUNK_POINTS] @ planes[:, :3].T - planes[:, 3]).max(axis=1)  # -depth
        out[s : s + CHUNK_POINTS] = outside < -tol[s : s + CHUNK_POINTS]
    return out


def _coarse_vertices(verts: list[np.ndarray], group_start: np.ndarray) -> dict[str, np.ndarray]:
    """Per link (pieces group_start[g] : group_start[g + 1] of verts): up to COARSE_VERTICES of its hull vertices
    and the largest distance of any of them to the nearest one kept (HandCollisionModel.coarse*)."""
    from unigrasp.clouds.fps import farthest_point_sample

    coarse, start, gap = [], [0], []
    for a, b in pairwise(group_start):
        v = np.vstack(verts[a:b])
        keep = v[farthest_point_sample(v, min(COARSE_VERTICES, len(v)))] if len(v) > COARSE_VERTICES else v
        d = np.full(len(v), np.inf)
        for c in range(0, len(keep), 64):  # bounded memory: (V, 64) at a time
            d = np.minimum(d, np.linalg.norm(v[:, None] - keep[None, c:c + 64], axis=2).min(axis=1))
        coarse.append(keep)
        start.append(start[-1] + len(keep))
        gap.append(float(d.max()) if len(d) else 0.0)
    return {"coarse": np.vstack(coarse) if coarse else np.zeros((0, 3)), "coarse_start": np.array(start),
            "coarse_gap": np.array(gap)}


def _reaches(model: HandCollisionModel, Rw: np.ndarray, tw: np.ndarray, support_plane: tuple[np.ndarray, float],
             depth: float) -> np.ndarray:
    """(B,) bool: some hull vertex of the links at world poses Rw (B, G, 3, 3), tw (B, G, 3) lies more than depth
    below the plane ``normal . p = offset``. Exact: per link, its bounding sphere clears most poses, its coarse
    vertices (within coarse_gap of every vertex) decide most of the rest, all its vertices the remainder."""
    nrm, off = unit_plane(support_plane)
    u = np.einsum("blji,j->bli", Rw, nrm)  # the plane normal in each link frame
    h0 = tw @ nrm - off  # (B, G) height of each link frame's origin
    sphere = np.einsum("bli,li->bl", u, model.group_centre) + h0 - model.group_radius
    out = np.zeros(len(Rw), dtype=bool)
    for g in range(len(model.groups)):  # links; each only for the poses still undecided
        todo = np.flatnonzero(~out & (sphere[:, g] < -depth))
        if not len(todo):
            continue
        c = model.coarse[model.coarse_start[g]:model.coarse_start[g + 1]]
        low = (u[todo, g] @ c.T).min(axis=1) + h0[todo, g]  # >= the true lowest point, by at most the gap
        out[todo[low < -depth]] = True
        unsure = todo[(low >= -depth) & (low - model.coarse_gap[g] < -depth)]
        if len(unsure):
            v = model.verts[model.vert_start[model.group_start[g]]:model.vert_start[model.group_start[g + 1]]]
            out[unsure] = (u[unsure, g] @ v.T).min(axis=1) + h0[unsure, g] < -depth
    return out


def reaches_below(hand: Hand, R: np.ndarray, t: np.ndarray, x: np.ndarray, support_plane: tuple[np.ndarray, float],
                  depth: float = LINK_TOL_M) -> np.ndarray:
    """(B,) bool: does the hand, at root poses (R, t) (B, 3, 3), (B, 3) and joints x (B, d) -- or one
    configuration (1, d) for every pose -- reach more than ``depth`` below the support plane? With the default
    depth this is the table part of :func:`hand_collides`."""
    model = collision_model(hand)
    if not len(model.links) or not len(R):
        return np.zeros(len(R), dtype=bool)
    x = np.atleast_2d(x)
    Rl, pl = hand.tree.link_poses(x, model.groups)  # one configuration (1, d) serves every pose
    Rw = np.einsum("bij,bljk->blik", R, np.broadcast_to(Rl, (len(R), *Rl.shape[1:])))
    tw = np.einsum("bij,blj->bli", R, np.broadcast_to(pl, (len(R), *pl.shape[1:]))) + t[:, None]
    return _reaches(model, Rw, tw, support_plane, depth)


def below_plane(hand: Hand, R: np.ndarray, t: np.ndarray, x: np.ndarray, support_plane: tuple[np.ndarray, float]
                ) -> np.ndarray:
    """(B,) bool: does the hand reach more than LINK_TOL_M below the support plane (the table part of
    :func:`hand_collides`)?"""
    return reaches_below(hand, R, t, x, support_plane, LINK_TOL_M)


def hand_collides(
    hand: Hand,
    R: np.ndarray,
    t: np.ndarray,
    x: np.ndarray,
    points: np.ndarray,
    support_plane: tuple[np.ndarray, float] | None = None,
    *,
    contacts: np.ndarray | None = None,
) -> np.ndarray:
    """Does the hand, at root poses (R, t) and joints x, penetrate the object points or the table?

    R : (B, 3, 3), t : (B, 3), x : (B, d); points : (P, 3) object cloud (shared) or (B, P, 3).
    support_plane : (normal (3,), offset) -- the hand must stay on the side ``normal . p >= offset``.
    contacts : (B, k, 3) world contact point of each finger, the centres of the regions where its distal
    phalanx may press TIP_TOL_M deep (default: the fingers' pad points at the solution).
    Returns (B,) bool, True where it collides.
    """
    model = collision_model(hand)
    x = np.atleast_2d(x)
    B = len(R)
    hit = np.zeros(B, dtype=bool)
    if not len(model.links) or not B:
        return hit
    Rl, pl = hand.tree.link_poses(x, model.groups)  # (B, G, 3, 3), (B, G, 3) root frame, one per link
    Rw = np.einsum("bij,bljk->blik", R, Rl)  # link frames in the world
    tw = np.einsum("bij,blj->bli", R, pl) + t[:, None]
    if contacts is None:
        p, _ = hand.tip_frames(x)
        contacts = np.einsum("bij,bkj->bki", R, p) + t[:, None]
    contacts = np.asarray(contacts, dtype=float)
    if support_plane is not None:
        hit |= _reaches(model, Rw, tw, support_plane, LINK_TOL_M)
    P = np.asarray(points, dtype=float)
    Pb = np.broadcast_to(P, (B, *P.shape[-2:])) if P.ndim == 2 else P
    cw = np.einsum("blij,lj->bli", Rw, model.group_centre) + tw  # (B, G, 3) sphere centres in the world
    lo_all, hi_all = model.box[:, 0] + LINK_TOL_M, model.box[:, 1] - LINK_TOL_M  # boxes shrunk by the least tol
    for g in range(len(model.groups)):
        # Per link: its bounding sphere keeps the (candidate, point) pairs that can touch it, those go into
        # the link frame, R^T (p - t), and the pieces' boxes reject most of them. Candidates that already
        # collide are not tested again (the answer is an OR over links; most rejected grasps hit early).
        act = np.flatnonzero(~hit)
        if not len(act):
            break
        Pa = P[None] if P.ndim == 2 else Pb[act]  # (1 or A, P, 3)
        reach = max(model.group_radius[g] - LINK_TOL_M, 0.0)
        diff = Pa - cw[act, g, None, :]
        ba, pp = nonzero_2d(np.einsum("bpi,bpi->bp", diff, diff) < reach**2)
        if not len(ba):
            continue
        bb = act[ba]
        if len(bb) > DENSE_FRACTION * len(act) * Pb.shape[1]:  # most points near: transform them all at once
            q = np.matmul(Pa - tw[act, g, None, :], Rw[act, g])[ba, pp]
        else:
            q = np.einsum("nji,nj->ni", Rw[bb, g], Pb[bb, pp] - tw[bb, g])
        s0, s1 = model.group_start[g], model.group_start[g + 1]
        inbox = np.all((q[:, None] > lo_all[s0:s1]) & (q[:, None] < hi_all[s0:s1]), axis=2)  # (M, pieces)
        for s in range(s0, s1):
            keep = np.flatnonzero(inbox[:, s - s0])
            if not len(keep):
                continue
            tol = np.full(len(keep), LINK_TOL_M)
            f = model.finger[s]
            if f >= 0:  # this finger's distal phalanx: the contact region's tolerance near its contact
                near = np.linalg.norm(Pb[bb[keep], pp[keep]] - contacts[bb[keep], f], axis=1) < CONTACT_REGION_M
                tol[near] = TIP_TOL_M
            inside = _depth_beyond(q[keep], model.planes[s, : model.n_facets[s]], tol)
            hit[bb[keep[inside]]] = True
    return hit
