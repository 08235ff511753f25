"""The validity oracle: one definition of "a valid grasp", used by the labels, the evaluation and the service.

    valid(hand, cloud, contact sets) = force closure  AND  IK success  AND  collision free

Force closure is decided on the cloud's points and (outward) normals with the paper's friction
(mu 0.5 for two contacts, 0.65 for more), torques scaled by the object radius (largest distance of
a cloud point from the cloud centroid). IK (:func:`unigrasp.grasp.ik.solve_ik`) runs only on the
sets that are in force closure, and collision (:func:`unigrasp.grasp.collision.hand_collides`) only
on the IK successes, so each stage sees fewer candidates than the one before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from unigrasp.grasp.collision import hand_collides
from unigrasp.grasp.force_closure import force_closure
from unigrasp.grasp.ik import RETRY_SEEDS as IK_RETRY_SEEDS
from unigrasp.grasp.ik import SOLUTION_FIELDS, IKResult, solve_ik
from unigrasp.hands.model.hand import Hand

#: Rounds of re-solving colliding IK solutions from new random seeds, and seeds per round.
COLLISION_RETRIES = 2
RETRY_SEEDS = 4


@dataclass
class Cloud:
    """An object point cloud. points, normals : (P, 3), normals outward and unit; centroid (3,), radius."""

    points: np.ndarray
    normals: np.ndarray

    def __post_init__(self) -> None:
        self.points = np.asarray(self.points, dtype=float)
        self.normals = np.asarray(self.normals, dtype=float)
        if self.points.ndim != 2 or self.points.shape[1] != 3 or self.points.shape != self.normals.shape:
            raise ValueError(f"points and normals must be (P, 3) alike, got {self.points.shape}, {self.normals.shape}")
        if not (np.isfinite(self.points).all() and np.isfinite(self.normals).all()):
            raise ValueError("points and normals must be finite")
        self.normals = self.normals / np.maximum(np.linalg.norm(self.normals, axis=1, keepdims=True), 1e-12)

    @property
    def centroid(self) -> np.ndarray:
        return self.points.mean(0)

    @property
    def radius(self) -> float:
        return float(max(np.linalg.norm(self.points - self.centroid, axis=1).max(), 1e-6))


@dataclass
class Verdict:
    """Per candidate (B,): the three tests, the force-closure quality, and the IK solution.

    ``ik`` holds solutions only for the candidates in force closure, in the order of ``ik_index``
    (indices into the batch); elsewhere ``ik_success`` is False.
    """

    valid: np.ndarray
    force_closure: np.ndarray
    quality: np.ndarray
    ik_success: np.ndarray
    collision_free: np.ndarray
    ik: IKResult | None
    ik_index: np.ndarray

    def solution(self, b: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, int] | None:
        """(R, t, x, assignment, residual, pad) of candidate b, or None without an IK solution (``pad``:
        which pad points touch, :attr:`unigrasp.grasp.ik.IKResult.pad`)."""
        if self.ik is None or not self.ik_success[b]:
            return None
        i = int(np.flatnonzero(self.ik_index == b)[0])
        return (self.ik.R[i], self.ik.t[i], self.ik.x[i], self.ik.assignment[i], float(self.ik.residual[i]),
                int(self.ik.pad[i]))


def _assigned(points: np.ndarray, assignment: np.ndarray) -> np.ndarray:
    """(B, k, 3) the contact each finger touches: points (B, k, 3) in set order, assignment (B, k)."""
    return np.take_along_axis(points, assignment[..., None], axis=1)


def validate(
    hand: Hand,
    cloud: Cloud,
    contact_sets: np.ndarray,
    *,
    support_plane: tuple[np.ndarray, float] | None = None,
    mu: float | None = None,
    seed: int = 0,
    collision_retries: int = COLLISION_RETRIES,
    ik_retry_seeds: int = IK_RETRY_SEEDS,
    closure: tuple[np.ndarray, np.ndarray] | None = None,
    ik_orders: str = "both",
) -> Verdict:
    """Check B candidate contact sets (B, k) of cloud indices, k = hand.n_fingers, in one batch.

    IK solutions that collide are re-solved from random joint seeds up to ``collision_retries`` times;
    ``ik_retry_seeds`` is the IK's own retry effort for sets its first seeds do not solve (``solve_ik``'s
    ``retry_seeds``; 0: none). Lower efforts can only find fewer valid sets, never others: the oracle's
    definition is the default effort. ``ik_orders`` is ``solve_ik``'s ``orders`` (4+ fingers): "union", one
    pass over every finger order, searches another way (faster; it may find a set the default misses, as a
    real solution, and miss a few the default finds), so it is for a quick pass, not for the oracle.
    ``closure`` : (fc, quality) of the sets, when the caller already has them with the same ``mu`` (they are
    not computed again).
    Collision allows the pad's 5 mm only within CONTACT_REGION_M of each finger's own contact point.
    """
    sets = np.asarray(contact_sets, dtype=int)
    if sets.ndim != 2 or sets.shape[1] != hand.n_fingers:
        raise ValueError(f"contact_sets must be (B, {hand.n_fingers}) indices, got {sets.shape}")
    if sets.size and (sets.min() < 0 or sets.max() >= len(cloud.points)):
        raise ValueError(f"contact indices must be in 0..{len(cloud.points) - 1}")
    B = len(sets)
    p, n = cloud.points[sets], cloud.normals[sets]
    if closure is not None:
        fc, quality = np.asarray(closure[0], dtype=bool), np.asarray(closure[1], dtype=float)
        if fc.shape != (B,) or quality.shape != (B,):
            raise ValueError(f"closure must be two ({B},) arrays, got {fc.shape} and {quality.shape}")
    elif B:
        fc, quality = force_closure(p, n, mu=mu, centroid=cloud.centroid, radius=cloud.radius)
    else:
        fc, quality = np.zeros(0, dtype=bool), np.zeros(0)
    ik_index = np.flatnonzero(fc)
    ik_ok = np.zeros(B, dtype=bool)
    free = np.zeros(B, dtype=bool)
    res = None
    if len(ik_index):
        # Prefer solutions that come in from outside: down onto the table when there is one, else
        # from the grasp's side of the object towards its centroid.
        if support_plane is not None:
            prefer = -np.asarray(support_plane[0], dtype=float)[None].repeat(len(ik_index), 0)
        else:
            prefer = cloud.centroid - p[ik_index].mean(1)
        res = solve_ik(hand, p[ik_index], n[ik_index], seed=seed, prefer=prefer, support_plane=support_plane,
                       retry_seeds=ik_retry_seeds, orders=ik_orders)
        ik_ok[ik_index] = res.success
        solved = np.flatnonzero(res.success)
        pk = p[ik_index]  # (F, k, 3) the contact points of the sets in closure
        hit = hand_collides(hand, res.R[solved], res.t[solved], res.x[solved], cloud.points, support_plane,
                            contacts=_assigned(pk[solved], res.assignment[solved]))
        free[ik_index[solved]] = ~hit
        # IK does not see the object: a solution may pass a finger through it while another joint
        # configuration reaches the same contacts from outside. Retry the colliding ones from random seeds.
        rng = np.random.default_rng(seed)
        for _ in range(collision_retries if hand.dof else 0):
            again = solved[hit]
            if not len(again):
                break
            seeds = rng.uniform(hand.lower, hand.upper, size=(RETRY_SEEDS, hand.dof))
            alt = solve_ik(hand, p[ik_index[again]], n[ik_index[again]], x_seeds=seeds, retry_seeds=0,
                           prefer=prefer[again], seed=int(rng.integers(1 << 31)), support_plane=support_plane,
                           orders=ik_orders)
            hit_alt = ~alt.success | hand_collides(hand, alt.R, alt.t, alt.x, cloud.points, support_plane,
                                                   contacts=_assigned(pk[again], alt.assignment))
            fixed = np.flatnonzero(~hit_alt)
            for name in SOLUTION_FIELDS:
                getattr(res, name)[again[fixed]] = getattr(alt, name)[fixed]
            if res.clear is not None:
                res.clear[again[fixed]] = True
            free[ik_index[again[fixed]]] = True
            hit[np.searchsorted(solved, again[fixed])] = False
    return Verdict(valid=fc & ik_ok & free, force_closure=fc, quality=quality, ik_success=ik_ok,
                   collision_free=free, ik=res, ik_index=ik_index)
