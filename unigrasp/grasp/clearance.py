"""Support-plane clearance: contacts too close to the table for any finger to touch without entering it.

A finger touches a contact with its pad point, the pad normal against the surface's outward normal m.
Its distal phalanx (every shape rigid with the tip link) then lies around the contact, and it may roll
freely about m. With the plane's normal u, write m_u = m . u, and for a vertex v of the phalanx
w = v - c (c the pad point, all in the tip frame) split into w_n = w . n_pad and a tangential part. At
roll angle th the vertex lies at height

    h - m_u w_n + s (w . e_th),   s = sqrt(1 - m_u^2),

above the plane (e_th the tangent direction that maps onto the plane normal's tangential part), so the
phalanx stays above the plane, at the best roll, only if

    h >= need(m_u) = min_th max_v [ m_u w_n - s (w . e_th) ].

On a vertical wall (m_u = 0) that is the phalanx's smallest reach from the pad point along the pad; on
a top face (m_u = 1) it is about 0. The IK may leave a pad within CONTACT_TOL_M of its contact and its
normal within NORMAL_TOL_DEG, and the collision test allows LINK_TOL_M below the plane, so the test
uses the least need within that angle and allows SLACK_M: it rejects (almost) only sets the oracle
rejects too (measured on the dataset's oracle-checked sets: docs/RESULTS.md "Table clearance").

Which finger touches which contact is the IK's choice, so a contact is kept if any finger's need is met.
The tables are computed once per hand (a grid of m_u, a grid of roll angles, the pieces' hull vertices)
and cached on it; the test itself is a table lookup per contact, vectorised over the sets.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from unigrasp.constants import NORMAL_TOL_DEG
from unigrasp.geometry import unit_plane
from unigrasp.grasp.collision import LINK_TOL_M, collision_model
from unigrasp.grasp.ik import distal_hand, rolled_hand
from unigrasp.hands.model.hand import Hand

#: Grid of the contact normal's elevation above the plane (radians, -pi/2 .. pi/2), and of roll angles.
ELEVATIONS = 91
ROLLS = 72
#: How much lower than its need a contact may lie: the collision test's tolerance below the plane. (The IK
#: may leave a pad CONTACT_TOL_M off its contact, but adding that too rejected a third fewer of the sets
#: the oracle rejects, and with this slack 1 of 9951 oracle-valid catalog sets of dataset v2 was rejected.)
SLACK_M = LINK_TOL_M


def elevations() -> np.ndarray:
    """The grid of outward-normal elevations above the plane (radians) the tables are computed on."""
    return np.linspace(-np.pi / 2, np.pi / 2, ELEVATIONS)


def phalanx_vertices(hand: Hand, f: int) -> np.ndarray:
    """(V, 3) hull vertices of the pieces rigid with finger f's tip link, in the tip link frame."""
    model = collision_model(hand)
    tip = int(hand.tip_links[f])
    pieces = np.flatnonzero((model.finger == f) | (model.links == tip))
    if not len(pieces):
        return np.zeros((0, 3))
    links = np.unique(model.links[pieces])
    R, p = hand.tree.link_poses(hand.central[None], np.r_[tip, links])  # (1, 1 + n, 3, 3), (1, 1 + n, 3)
    Rt, pt = R[0, 0], p[0, 0]
    out = []
    for s in pieces:
        li = int(np.flatnonzero(links == model.links[s])[0]) + 1
        v = model.verts[model.vert_start[s]:model.vert_start[s + 1]]
        world = v @ R[0, li].T + p[0, li]
        out.append((world - pt) @ Rt)  # into the tip frame
    return np.vstack(out)


def clearance_table(hand: Hand) -> np.ndarray:
    """need : (k, ELEVATIONS) metres, finger f's least contact height at each outward-normal elevation, the
    least of :func:`exact_need` within NORMAL_TOL_DEG (the IK's tilt) of it, with the contact offset, the
    distal pad point (:func:`unigrasp.grasp.ik.distal_hand`) or the rolled tip (:func:`unigrasp.grasp.ik.
    rolled_hand`) touching. Cached on the hand."""
    cached = hand.info.get("clearance_table")
    if isinstance(cached, np.ndarray):
        return cached
    el = elevations()
    hulls = phalanx_hulls(hand)  # the same phalanx for every variant: only the pad point and normal differ
    need = exact_need(hand, hulls)
    for variant in (distal_hand(hand), rolled_hand(hand)):  # the other points the IK may touch with
        if variant is not None:
            need = np.minimum(need, exact_need(variant, hulls))
    # The IK may tilt the pad by up to NORMAL_TOL_DEG: the least need within that angle of each elevation.
    reach = np.abs(el[:, None] - el[None]) <= np.radians(NORMAL_TOL_DEG)  # (E, E)
    need = np.where(reach[None], need[:, None, :], np.inf).min(axis=2)
    need.flags.writeable = False
    hand.info["clearance_table"] = need
    return need


def hull_vertices(V: np.ndarray) -> np.ndarray:
    """The vertices of the convex hull of the points ``V`` (N, 3): a support function's largest value over V is
    the same over them (V itself where qhull finds no volume: fewer than 5 points, or all in a plane)."""
    if len(V) < 5:
        return V
    try:
        return V[ConvexHull(V).vertices]
    except QhullError:
        return V


def phalanx_hulls(hand: Hand) -> list[np.ndarray]:
    """Per finger, the hull vertices (:func:`hull_vertices`) of :func:`phalanx_vertices`, tip link frame."""
    return [hull_vertices(phalanx_vertices(hand, f)) for f in range(hand.n_fingers)]


def exact_need(hand: Hand, hulls: list[np.ndarray] | None = None) -> np.ndarray:
    """(k, ELEVATIONS) metres: need(m_u) of the module docstring per finger, the pad exactly against the
    surface, at the elevations ``arcsin(m_u)`` of :func:`elevations` (0 for a finger without geometry).

    The depth of vertex v at (m_u, roll th) is w . d with d = m_u n - s (cos th a + sin th b) (a, b the pad
    plane's axes), so its largest over the vertices is a support function: one product of the (E x ROLLS, 3)
    directions with the vertices of the phalanx's hull (:func:`hull_vertices`), minus the pad point's own
    term. ``hulls``: :func:`phalanx_hulls` of the hand (or of a variant sharing its collision model), when
    already computed."""
    k = hand.n_fingers
    el = elevations()
    mu, s = np.sin(el), np.cos(el)  # m . u and the tangential share
    th = np.linspace(0.0, 2 * np.pi, ROLLS, endpoint=False)
    need = np.zeros((k, ELEVATIONS))
    hulls = phalanx_hulls(hand) if hulls is None else hulls
    for f in range(k):  # fingers (a handful), each one product over elevations x rolls and vertices
        V = hulls[f]
        if not len(V):
            continue
        n = hand.tip_normals[f] / np.linalg.norm(hand.tip_normals[f])
        a = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        a /= np.linalg.norm(a)
        b = np.cross(n, a)
        tang = np.cos(th)[:, None] * a + np.sin(th)[:, None] * b  # (ROLLS, 3)
        d = mu[:, None, None] * n - s[:, None, None] * tang[None]  # (E, ROLLS, 3)
        depth = (d.reshape(-1, 3) @ V.T).max(axis=1).reshape(ELEVATIONS, ROLLS) - d @ hand.tip_offsets[f]
        need[f] = depth.min(axis=1)
    return need


def clears_support(hand: Hand, points: np.ndarray, normals: np.ndarray, sets: np.ndarray,
                   support_plane: tuple[np.ndarray, float] | None, slack: float = SLACK_M) -> np.ndarray:
    """(K,) bool: the (K, k) index sets whose every contact is high enough above the support plane for some
    finger to touch it (True everywhere without a plane). points, normals : (P, 3), normals outward."""
    sets = np.asarray(sets, dtype=int).reshape(-1, hand.n_fingers)
    if support_plane is None or not len(sets):
        return np.ones(len(sets), dtype=bool)
    u, offset = unit_plane(support_plane)
    height = points @ u - offset  # (P,)
    elev = np.arcsin(np.clip(normals @ u, -1.0, 1.0))
    g = np.clip(np.rint((elev + np.pi / 2) / np.pi * (ELEVATIONS - 1)).astype(int), 0, ELEVATIONS - 1)
    need = clearance_table(hand).min(axis=0)  # any finger may take the contact
    ok = height + slack >= need[g]  # (P,)
    return ok[sets].all(axis=1)
