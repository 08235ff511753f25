"""Why a grasp search returned fewer grasps than asked: hints read off the stage counts.

A search is "rank contact sets, then verify them in rank order" (:mod:`unigrasp.grasp.verify`), and
:class:`~unigrasp.grasp.verify.VerifyStats` counts what each stage let through. :func:`explain` turns
those counts, the cloud and the request into plain hints (budget spent, a cloud in millimetres, every
candidate below the table, nothing in force closure, IK never converged, every solution colliding...),
most fundamental first. It only reads numbers the search produced, so the command line prints it and
the service could return it. :func:`stage_counts` is the one-line form of the counts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from unigrasp.clouds.check import MAX_SPAN_M, units_problem
from unigrasp.geometry import unit_plane
from unigrasp.grasp.verify import VerifyStats
from unigrasp.hands.model.hand import Hand


@dataclass(frozen=True)
class Hint:
    """One reason for missing grasps. code : a stable identifier (below); message : what to do about it.

    Codes: ``cloud-too-large``, ``cloud-too-small``, ``no-candidates``, ``no-force-closure``,
    ``below-support-plane``, ``budget-spent-before-ik``, ``ik-never-converged``, ``all-collide``,
    ``budget-spent``, ``candidates-exhausted``.
    """

    code: str
    message: str


def stage_counts(stats: VerifyStats, evaluated: int, returned: int) -> str:
    """The funnel on one line: candidates >= in force closure >= checked >= IK solved >= collision free >= returned."""
    return (f"{stats.candidates} candidates, {stats.force_closure} in force closure, {evaluated} checked, "
            f"{stats.ik_solved} IK solved, {stats.collision_free} collision free, {returned} returned"
            + (" (time budget spent)" if stats.timed_out else ""))


def hand_opening(hand: Hand) -> float:
    """The widest the fingertip contact points spread apart (m) over the hand's joint range (its
    central configuration and boundary corners): an object wider than this cannot fit between them."""
    p, _ = hand.tip_frames(hand.configurations())  # (C, k, 3)
    if p.shape[1] < 2:
        return 0.0
    gap = np.linalg.norm(p[:, :, None] - p[:, None, :], axis=-1)  # (C, k, k)
    return float(gap.max())


def narrowest_width(points: np.ndarray) -> float:
    """The cloud's width (m) in its thinnest direction, over its convex hull's face normals (the exact
    minimum width of the hull, up to edge-edge directions); the smallest extent for a flat cloud."""
    from scipy.spatial import ConvexHull, QhullError

    P = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(P) < 4:
        return float(np.ptp(P, axis=0).min()) if len(P) else 0.0
    try:
        hull = ConvexHull(P)
    except QhullError:  # flat or degenerate: no volume, so no width
        return 0.0
    V = P[hull.vertices]
    return float(np.ptp(V @ hull.equations[:, :3].T, axis=0).min())


def explain(
    stats: VerifyStats,
    *,
    returned: int,
    top_k: int,
    evaluated: int,
    points: np.ndarray | None = None,
    support_plane: tuple[np.ndarray, float] | None = None,
    hand: Hand | None = None,
    timeout_s: float | None = None,
) -> list[Hint]:
    """Hints for a search that returned ``returned`` of ``top_k`` grasps; [] when it found them all.

    stats : the search's stage counts; evaluated : how many sets the verifier checked; points : (P, 3)
    the cloud it searched (for the units check and the object's width); hand : for its opening width.
    An implausible cloud is reported even when grasps were found (the service refuses such a cloud).
    """
    hints: list[Hint] = []
    if points is not None:
        problem = units_problem(points)
        if problem is not None:
            span = float(np.ptp(np.asarray(points, dtype=float).reshape(-1, 3), axis=0).max())
            code = "cloud-too-large" if span > MAX_SPAN_M else "cloud-too-small"
            hints.append(Hint(code, problem + " (the service refuses such a cloud)"))
    if returned >= top_k:
        return hints
    budget = f" ({timeout_s:g} s)" if timeout_s is not None else ""
    if stats.candidates == 0:
        hints.append(Hint("no-candidates", "no contact set passed the candidate heuristics: the cloud has too few "
                          "points or its normals are inconsistent; send a denser cloud, or its surface normals"))
        return hints
    if stats.force_closure == 0:
        hints.append(Hint("no-force-closure", f"none of the {stats.candidates} candidate contact sets is in force "
                          "closure: check that the normals point out of the object (estimated ones point away from "
                          "the centroid), and that the cloud covers more than one side of it"))
        return hints
    if support_plane is not None and stats.below_support >= stats.force_closure:
        where = ""
        if points is not None:
            n, offset = unit_plane(support_plane)
            height = np.asarray(points, dtype=float) @ n - offset
            where = f" ({int(np.count_nonzero(height < 0))} of {len(height)} cloud points lie below it)"
        hints.append(Hint("below-support-plane", f"every one of the {stats.force_closure} candidates in force closure "
                          f"has a contact below the support plane{where}: the hand would have to enter the table. "
                          "The plane is normal . x = offset with the normal pointing up, out of the table: check "
                          "its sign and offset, and that the cloud is in the same frame"))
    elif support_plane is not None and stats.too_low >= stats.force_closure:
        hints.append(Hint("too-close-to-support", f"every one of the {stats.force_closure} candidates in force "
                          "closure has a contact too close to the support plane for this hand's fingertips to "
                          "touch it without entering the table: the object is too flat for this hand, or it lies "
                          "lower than the plane says"))
    if evaluated == 0 and stats.timed_out:
        hints.append(Hint("budget-spent-before-ik", f"the time budget{budget} ran out before the verifier checked "
                          f"any of the {stats.force_closure} candidates in force closure (ranking took it all): "
                          "raise --timeout"))
        return hints
    if evaluated > 0 and stats.ik_solved == 0:
        reach = ""
        if hand is not None and points is not None:
            opening, width = hand_opening(hand), narrowest_width(points)
            reach = (f"; the object's narrowest width is {width * 100:.3g} cm and the hand's fingertips spread at "
                     f"most {opening * 100:.3g} cm apart")
            if width > opening:
                reach += ": the object is too large for this hand"
        hints.append(Hint("ik-never-converged", f"IK converged on none of the {evaluated} candidates checked: no hand "
                          f"pose puts every fingertip on its contact with the pad facing the surface{reach}"))
    elif stats.ik_solved > 0 and stats.collision_free == 0:
        table = " or the support plane" if support_plane is not None else ""
        hints.append(Hint("all-collide", f"all {stats.ik_solved} IK solutions collide with the object{table}: the "
                          "fingers or the palm cannot reach the contacts from outside"
                          + (f" ({stats.below_support} candidates have a contact below the plane)"
                             if stats.below_support else "")))
    if stats.timed_out:
        hints.append(Hint("budget-spent", f"the time budget{budget} ran out after {evaluated} of the "
                          f"{stats.force_closure} candidates in force closure were checked, with {returned} of "
                          f"{top_k} grasps found: raise --timeout to look further"))
    elif evaluated >= stats.force_closure - stats.too_low and evaluated:
        low = f" ({stats.too_low} more were too close to the support plane)" if stats.too_low else ""
        hints.append(Hint("candidates-exhausted", f"every one of the {stats.force_closure - stats.too_low} candidates "
                          f"in force closure{low} was checked and {returned} of {top_k} are valid: try another --seed "
                          "or a denser cloud"))
    return hints
