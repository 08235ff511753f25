"""The heuristic masks between PSSN stages (paper III-B, after Borst et al.), on predicted normals.

Each takes the points and normals of the kept sets and of the candidates and returns which
(set, candidate) extensions may be scored; the others get MASKED_LOGIT before top-k.

* pairs: the two normals oppose, n_i . n_j < pair_cos (-0.5: more than 120 degrees apart);
* triplets: every side > min_side_m; the largest inner angle < max_angle_deg; every normal points out of
  the triangle (at < 90 degrees to its two edges, taken from the other vertices); and the friction cone
  (mu): a contact force in the contacts' plane can lie inside every cone, i.e. each normal is within
  atan(mu) of that plane (|n . u| < sin(atan(mu)), u the triangle's normal) -- our form of the
  original's check with the same mu = 0.42;
* 4 and more contacts: the new point is > min_side_m from every member and its normal points away from
  the members' centroid.

Every test over (set, candidate) is written with dot products between the sets' points and normals and the
candidates' (a (K, 3) x (3, M) matmul each), never with (K, M, 3) differences, which cost as much as the
stage's own scoring; points are taken about the candidates' centroid first (:func:`layers.centred`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch

from training.models.config import PSSNConfig
from training.models.layers import centred, dot, square_distances


def pair_mask(n_set: torch.Tensor, n_cand: torch.Tensor, cfg: PSSNConfig) -> torch.Tensor:
    """n_set : (B, K, 3) normals of the first points, n_cand : (B, M, 3) -> (B, K, M) bool."""
    return (n_set @ n_cand.transpose(1, 2)) < cfg.pair_cos


class Triangle(NamedTuple):
    """The triangles (pair a b, candidate c) as dot products (matmul form): per pair (B, K, 1), per candidate
    (B, 1, M) or per (pair, candidate) (B, K, M); points centred on the candidates' centroid (``centred``)."""

    a: torch.Tensor  # (B, K, 3) the pairs' first points
    b: torch.Tensor  # (B, K, 3) and second points
    na: torch.Tensor  # (B, K, 3) their normals
    nb: torch.Tensor
    c: torch.Tensor  # (B, M, 3) the candidates
    nc: torch.Tensor
    ab: torch.Tensor  # (B, K, 3) b - a
    lab: torch.Tensor  # (B, K, 1) |b - a|
    lca: torch.Tensor  # (B, K, M) |a - c|
    ab_c: torch.Tensor  # (B, K, M) (b - a) . c
    ab_a: torch.Tensor  # (B, K, 1) (b - a) . a
    shape_ok: torch.Tensor  # (B, K, M) every side longer than min_side_m, every inner angle under max_angle_deg


def _triangle(p_set: torch.Tensor, n_set: torch.Tensor, p_cand: torch.Tensor, n_cand: torch.Tensor,
              cfg: PSSNConfig) -> Triangle:
    """p_set, n_set : (B, K, 2, 3) the pairs; p_cand, n_cand : (B, M, 3) -> their :class:`Triangle`."""
    c, ps = centred(p_cand, p_set)
    a, b = ps[:, :, 0], ps[:, :, 1]
    na, nb = n_set[:, :, 0], n_set[:, :, 1]
    ab = b - a
    cT = c.transpose(1, 2)
    cc = dot(c, c).unsqueeze(1)
    ac, bc = a @ cT, b @ cT
    lab = ab.norm(dim=-1, keepdim=True)
    lbc = (cc + dot(b, b).unsqueeze(-1) - 2 * bc).clamp_min(0).sqrt()
    lca = (cc + dot(a, a).unsqueeze(-1) - 2 * ac).clamp_min(0).sqrt()
    sides = torch.minimum(torch.minimum(lab, lbc), lca) > cfg.min_side_m
    # cos of the inner angle at each vertex: all above cos(max angle)
    cmin = math.cos(math.radians(cfg.max_angle_deg))
    eps = 1e-12
    ab_c, ab_a, ab_b = ab @ cT, dot(ab, a).unsqueeze(-1), dot(ab, b).unsqueeze(-1)
    cos_a = (ab_c - ab_a) / (lab * lca + eps)  # -(b - a) . (a - c)
    cos_b = (ab_b - ab_c) / (lab * lbc + eps)  # -(b - a) . (c - b)
    cos_c = (cc - ac - bc + dot(a, b).unsqueeze(-1)) / (lbc * lca + eps)  # -(c - b) . (a - c)
    angles = (cos_a > cmin) & (cos_b > cmin) & (cos_c > cmin)
    return Triangle(a, b, na, nb, c, n_cand, ab, lab, lca, ab_c, ab_a, sides & angles)


def triangle_mask(p_set: torch.Tensor, n_set: torch.Tensor, p_cand: torch.Tensor, n_cand: torch.Tensor,
                  cfg: PSSNConfig) -> torch.Tensor:
    """p_set, n_set : (B, K, 2, 3) the pairs; p_cand, n_cand : (B, M, 3) -> (B, K, M) bool."""
    t = _triangle(p_set, n_set, p_cand, n_cand, cfg)
    cT, ncT = t.c.transpose(1, 2), t.nc.transpose(1, 2)
    nc_c = dot(t.nc, t.c).unsqueeze(1)
    # normals point out of the triangle: n_a . (a - b) > 0 and n_a . (a - c) > 0, and so on
    out = ((dot(t.na, -t.ab).unsqueeze(-1) > 0) & (dot(t.na, t.a).unsqueeze(-1) - t.na @ cT > 0)
           & (dot(t.nb, t.ab).unsqueeze(-1) > 0) & (dot(t.nb, t.b).unsqueeze(-1) - t.nb @ cT > 0)
           & (nc_c - t.b @ ncT > 0) & (nc_c - t.a @ ncT > 0))
    # the triangle's normal w = (b - a) x (c - a); for a normal x, x . w = c . (x x ab) - x . (ab x a)
    # (x of the pair) or ab . (c x n_c) - n_c . (ab x a) (the candidate's)
    aba = torch.cross(t.ab, t.a, dim=-1)
    wa = torch.cross(t.na, t.ab, dim=-1) @ cT - dot(t.na, aba).unsqueeze(-1)
    wb = torch.cross(t.nb, t.ab, dim=-1) @ cT - dot(t.nb, aba).unsqueeze(-1)
    wc = t.ab @ torch.cross(t.c, t.nc, dim=-1).transpose(1, 2) - aba @ ncT
    # |w|^2 = |ab|^2 |c - a|^2 - (ab . (c - a))^2
    lw = (t.lab**2 * t.lca**2 - (t.ab_c - t.ab_a) ** 2).clamp_min(0).sqrt().clamp_min(1e-9)
    s = math.sin(math.atan(cfg.mu)) * lw
    cone = (wa.abs() < s) & (wb.abs() < s) & (wc.abs() < s)
    return t.shape_ok & out & cone


def apart_mask(p_set: torch.Tensor, p_cand: torch.Tensor, cfg: PSSNConfig) -> torch.Tensor:
    """p_set : (B, K, 1, 3) first points, p_cand : (B, M, 3) -> (B, K, M): more than min_side_m apart."""
    c, p = centred(p_cand, p_set[:, :, 0])
    return square_distances(p, c) > cfg.min_side_m**2


def loose_triangle_mask(p_set: torch.Tensor, n_set: torch.Tensor, p_cand: torch.Tensor, n_cand: torch.Tensor,
                        cfg: PSSNConfig) -> torch.Tensor:
    """The triangle tests that oracle-valid triplets pass: sides, inner angles, and every normal pointing
    away from the contacts' centroid (not out of each edge, nor the friction-cone test) -> (B, K, M)."""
    t = _triangle(p_set, n_set, p_cand, n_cand, cfg)
    # n . (p - g) with g = (a + b + c) / 3, times 3
    cT, ncT = t.c.transpose(1, 2), t.nc.transpose(1, 2)
    away = ((dot(t.na, 2 * t.a - t.b).unsqueeze(-1) - t.na @ cT > 0)
            & (dot(t.nb, 2 * t.b - t.a).unsqueeze(-1) - t.nb @ cT > 0)
            & (2 * dot(t.nc, t.c).unsqueeze(1) - t.a @ ncT - t.b @ ncT > 0))
    return t.shape_ok & away


def spread_mask(p_set: torch.Tensor, p_cand: torch.Tensor, n_cand: torch.Tensor, cfg: PSSNConfig) -> torch.Tensor:
    """p_set : (B, K, m, 3) sets of m >= 3 points; p_cand, n_cand : (B, M, 3) -> (B, K, M) bool."""
    B, K, m, _ = p_set.shape
    c, p = centred(p_cand, p_set)
    far = (square_distances(p.reshape(B, K * m, 3), c) > cfg.min_side_m**2).reshape(B, K, m, -1).all(dim=2)
    g = p.mean(dim=2)  # (B, K, 3) the members' centroid
    return far & (dot(n_cand, c).unsqueeze(1) - g @ n_cand.transpose(1, 2) > 0)


def stage_mask(p_set: torch.Tensor, n_set: torch.Tensor, p_cand: torch.Tensor, n_cand: torch.Tensor,
               cfg: PSSNConfig) -> torch.Tensor:
    """The mask for extending sets of m points (p_set, n_set : (B, K, m, 3)) by a candidate -> (B, K, M).

    ``cfg.masks`` "paper": the tests above at every stage. "recall": only tests that the oracle's valid
    sets pass -- a 2-contact network keeps the opposing-normals test; with 3 or more contacts the first
    pair need only be apart (sets are built in S1 order, so any two members of a triplet may come first,
    and two fingers often press one face with parallel normals), and the triangle drops the edge and
    friction-cone tests (:func:`loose_triangle_mask`). Measured on dataset v2's oracle-verified 3-finger
    positives: the paper's triangle test passes 52 %, the loose one 95 %, and a random first pair passes
    the opposing-normals test half the time (docs/design-notes.md, "Network").
    """
    m = p_set.shape[2]
    loose = cfg.masks == "recall"
    if m == 1:
        if loose and cfg.n_fingers >= 3:
            return apart_mask(p_set, p_cand, cfg)
        return pair_mask(n_set[:, :, 0], n_cand, cfg)
    if m == 2:
        return (loose_triangle_mask if loose else triangle_mask)(p_set, n_set, p_cand, n_cand, cfg)
    return spread_mask(p_set, p_cand, n_cand, cfg)
