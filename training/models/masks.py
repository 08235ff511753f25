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
"""

from __future__ import annotations

import math

import torch

from training.models.config import PSSNConfig


def _unit(v: torch.Tensor) -> torch.Tensor:
    return v / v.norm(dim=-1, keepdim=True).clamp_min(1e-9)


def pair_mask(n_set: torch.Tensor, n_cand: torch.Tensor, cfg: PSSNConfig) -> torch.Tensor:
    """n_set : (B, K, 3) normals of the first points, n_cand : (B, M, 3) -> (B, K, M) bool."""
    return (n_set @ n_cand.transpose(1, 2)) < cfg.pair_cos


Vertices = tuple[torch.Tensor, torch.Tensor, torch.Tensor]


def _triangle(p_set: torch.Tensor, n_set: torch.Tensor, p_cand: torch.Tensor, n_cand: torch.Tensor,
              cfg: PSSNConfig) -> tuple[Vertices, Vertices, torch.Tensor]:
    """The triangles (pair, candidate) as broadcastable vertices a, b (B, K, 1, 3) and c (B, 1, M, 3), their
    normals, and (B, K, M) whether every side is longer than min_side_m and every inner angle under
    max_angle_deg."""
    a, b = p_set[:, :, 0].unsqueeze(2), p_set[:, :, 1].unsqueeze(2)
    na, nb = n_set[:, :, 0].unsqueeze(2), n_set[:, :, 1].unsqueeze(2)
    c, nc = p_cand.unsqueeze(1), n_cand.unsqueeze(1)
    ab, bc, ca = b - a, c - b, a - c
    lab, lbc, lca = ab.norm(dim=-1), bc.norm(dim=-1), ca.norm(dim=-1)
    sides = torch.minimum(torch.minimum(lab, lbc), lca) > cfg.min_side_m
    # cos of the inner angle at each vertex: all above cos(max angle)
    cmin = math.cos(math.radians(cfg.max_angle_deg))
    eps = 1e-12
    cos_a = -(ab * ca).sum(-1) / (lab * lca + eps)
    cos_b = -(ab * bc).sum(-1) / (lab * lbc + eps)
    cos_c = -(bc * ca).sum(-1) / (lbc * lca + eps)
    angles = (cos_a > cmin) & (cos_b > cmin) & (cos_c > cmin)
    return (a, b, c), (na, nb, nc), sides & angles


def triangle_mask(p_set: torch.Tensor, n_set: torch.Tensor, p_cand: torch.Tensor, n_cand: torch.Tensor,
                  cfg: PSSNConfig) -> torch.Tensor:
    """p_set, n_set : (B, K, 2, 3) the pairs; p_cand, n_cand : (B, M, 3) -> (B, K, M) bool."""
    (a, b, c), (na, nb, nc), shape_ok = _triangle(p_set, n_set, p_cand, n_cand, cfg)
    ab, bc, ca = b - a, c - b, a - c
    # normals point out of the triangle: n_a . (a - b) > 0 and n_a . (a - c) > 0, and so on
    out = (((na * -ab).sum(-1) > 0) & ((na * ca).sum(-1) > 0)
           & ((nb * ab).sum(-1) > 0) & ((nb * -bc).sum(-1) > 0)
           & ((nc * bc).sum(-1) > 0) & ((nc * -ca).sum(-1) > 0))
    u = _unit(torch.cross(ab.expand_as(ca), -ca, dim=-1))
    s = math.sin(math.atan(cfg.mu))
    cone = (((na * u).sum(-1).abs() < s) & ((nb * u).sum(-1).abs() < s) & ((nc * u).sum(-1).abs() < s))
    return shape_ok & out & cone


def spread_mask(p_set: torch.Tensor, p_cand: torch.Tensor, n_cand: torch.Tensor, cfg: PSSNConfig) -> torch.Tensor:
    """p_set : (B, K, m, 3) sets of m >= 3 points; p_cand, n_cand : (B, M, 3) -> (B, K, M) bool."""
    c = p_cand.unsqueeze(1).unsqueeze(3)  # (B, 1, M, 1, 3)
    far = ((c - p_set.unsqueeze(2)).norm(dim=-1) > cfg.min_side_m).all(dim=-1)  # (B, K, M)
    away = p_cand.unsqueeze(1) - p_set.mean(dim=2).unsqueeze(2)  # (B, K, M, 3)
    return far & ((n_cand.unsqueeze(1) * away).sum(-1) > 0)


def apart_mask(p_set: torch.Tensor, p_cand: torch.Tensor, cfg: PSSNConfig) -> torch.Tensor:
    """p_set : (B, K, 1, 3) first points, p_cand : (B, M, 3) -> (B, K, M): more than min_side_m apart."""
    return (p_cand.unsqueeze(1) - p_set[:, :, :1]).norm(dim=-1) > cfg.min_side_m


def loose_triangle_mask(p_set: torch.Tensor, n_set: torch.Tensor, p_cand: torch.Tensor, n_cand: torch.Tensor,
                        cfg: PSSNConfig) -> torch.Tensor:
    """The triangle tests that oracle-valid triplets pass: sides, inner angles, and every normal pointing
    away from the contacts' centroid (not out of each edge, nor the friction-cone test) -> (B, K, M)."""
    (a, b, c), (na, nb, nc), shape_ok = _triangle(p_set, n_set, p_cand, n_cand, cfg)
    g = (a + b + c) / 3.0
    away = (((na * (a - g)).sum(-1) > 0) & ((nb * (b - g)).sum(-1) > 0) & ((nc * (c - g)).sum(-1) > 0))
    return shape_ok & away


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
