"""Point Set Selection Network (paper III-B): N stages, each adding one contact to the kept sets.

    F0 (B, L, 64) = ObjectEncoder(points, hand)
    stage 1: logit per point (and a predicted normal); keep the top K1 points S1 (their features F1)
    stage n >= 2: score every (kept set of n-1 points, candidate in S1) from [f_1; ..; f_{n-1}; f_c]
                  -> 64 -> 1, masked (heuristics), keep the top K_n sets

Split-weight form: a Linear over a concatenation [a; b] equals W_a a + W_b b, so the set part
(B, K, (n-1) C) and the candidate part (B, K1, C) go through their halves of the first layer apart and
meet in a broadcast add; the (K x K1 x nC) concatenation is never built. Sets are kept with their
members' positions in S1 strictly increasing, so each unordered set appears once. Stage 1's S1 is the
candidate pool of every later stage (the paper does this for stage 3; stage-1 labels mark points in any
valid set, so one pool serves stage 2 as well).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import torch
from torch import nn

from training.models.config import HAND_FEATURE_DIM, PSSNConfig
from training.models.layers import centred, dot, gather, gather_rows, mlp, square_distances
from training.models.masks import stage_mask
from training.models.pointnet2 import ObjectEncoder
from unigrasp.inference.network_io import MASKED_BELOW, MASKED_LOGIT

#: Channels of :func:`set_geometry` per set member, and the length that scales its distances (metres).
GEOMETRY_CHANNELS = 4
GEOMETRY_SCALE_M = 0.1


def set_geometry(p_set: torch.Tensor, n_set: torch.Tensor, p_cand: torch.Tensor, n_cand: torch.Tensor) -> torch.Tensor:
    """p_set, n_set : (B, K, m, 3) the kept sets; p_cand, n_cand : (B, M, 3) -> (B, K, M, 4 m): per member j,
    |c - p_j| / 0.1 m, n_c . n_j, n_j . u and n_c . u with u the unit vector from p_j to c.

    In matmul form, as the masks (training/models/masks.py): every channel is a dot product between a member
    and a candidate, (K m, 3) x (3, M), about the candidates' centroid; the (K, M, m, 3) differences are never
    built (they were a fifth of the 3-finger graph's time)."""
    B, K, m, _ = p_set.shape
    c, ps = centred(p_cand, p_set.reshape(B, K * m, 3))
    ns = n_set.reshape(B, K * m, 3)
    cT, ncT = c.transpose(1, 2), n_cand.transpose(1, 2)
    d = square_distances(ps, c).sqrt().clamp_min(1e-9)  # (B, K m, M)
    ns_u = (ns @ cT - dot(ns, ps).unsqueeze(-1)) / d  # n_j . (c - p_j) / |c - p_j|
    nc_u = (dot(n_cand, c).unsqueeze(1) - ps @ ncT) / d  # n_c . (c - p_j) / |c - p_j|
    g = torch.stack([d / GEOMETRY_SCALE_M, ns @ ncT, ns_u, nc_u], dim=-1)  # (B, K m, M, 4)
    return g.reshape(B, K, m, -1, GEOMETRY_CHANNELS).transpose(2, 3).flatten(3)


def inner_geometry(p_set: torch.Tensor, n_set: torch.Tensor) -> torch.Tensor:
    """p_set, n_set : (B, K, m, 3) the kept sets -> (B, K, 4 m (m - 1) / 2): the set's own shape, per pair of
    members i < j the channels of :func:`set_geometry` (|p_j - p_i| / 0.1 m, n_i . n_j, n_i . u, n_j . u)."""
    pairs = list(itertools.combinations(range(p_set.shape[2]), 2))
    i, j = [a for a, _ in pairs], [b for _, b in pairs]
    diff = p_set[:, :, j] - p_set[:, :, i]  # (B, K, pairs, 3)
    d = diff.norm(dim=-1, keepdim=True).clamp_min(1e-9)
    u = diff / d
    ni, nj = n_set[:, :, i], n_set[:, :, j]
    g = torch.cat([d / GEOMETRY_SCALE_M, (ni * nj).sum(-1, keepdim=True), (ni * u).sum(-1, keepdim=True),
                   (nj * u).sum(-1, keepdim=True)], dim=-1)
    return g.flatten(2)


class SetStage(nn.Module):
    """Scores extensions of sets of ``m`` points by one candidate: [f_set (m C); f_cand (C)] -> hidden -> 1,
    and with ``geometry`` also [..; g (4 m); hand (H)] (g from :func:`set_geometry`).

    ``shape`` (sets of m >= 2 only): the set's own shape (:func:`inner_geometry`) joins the set's term, and the
    hand feature also scales the hidden units (h * (1 + W_gain hand)), so that which shapes a hand can take
    is not one offset shared by every hand. Both start at zero: a stage trained without them loads and
    scores as before, and training goes on from there."""

    def __init__(self, m: int, channels: int, hidden: int, geometry: bool = False, hand_dim: int = 0,
                 shape: bool = False) -> None:
        super().__init__()
        self.w_set = nn.Linear(m * channels, hidden)
        self.w_cand = nn.Linear(channels, hidden, bias=False)
        self.w_geo = nn.Linear(GEOMETRY_CHANNELS * m, hidden, bias=False) if geometry else None
        self.w_hand = nn.Linear(hand_dim, hidden, bias=False) if geometry else None
        pairs = m * (m - 1) // 2
        self.w_inner = nn.Linear(GEOMETRY_CHANNELS * pairs, hidden, bias=False) if shape and pairs else None
        self.w_gain = nn.Linear(hand_dim, hidden, bias=False) if shape and pairs else None
        for layer in (self.w_inner, self.w_gain):
            if layer is not None:
                nn.init.zeros_(layer.weight)
        self.norm = nn.LayerNorm(hidden)
        self.out = nn.Linear(hidden, 1)

    @property
    def sees_shape(self) -> bool:
        """Whether this stage takes the set's own shape (``inner``) and scales its hidden units by the hand."""
        return self.w_inner is not None

    def forward(self, f_set: torch.Tensor, f_cand: torch.Tensor, geo: torch.Tensor | None = None,
                hand: torch.Tensor | None = None, inner: torch.Tensor | None = None) -> torch.Tensor:
        """f_set (B, K, m C), f_cand (B, M, C) [, geo (B, K, M, 4 m), hand (B, H) [, inner (B, K, 2 m (m - 1))]]
        -> logits (B, K, M), split-weight form: only the geometry's few channels are laid out per (set,
        candidate)."""
        a = self.w_set(f_set)  # (B, K, hidden)
        if self.w_geo is None or self.w_hand is None:
            return self.out(torch.relu(self.norm(a.unsqueeze(2) + self.w_cand(f_cand).unsqueeze(1)))).squeeze(-1)
        if geo is None or hand is None:
            raise ValueError("this stage scores with the sets' geometry and the hand feature: pass both")
        a = a + self.w_hand(hand).unsqueeze(1)  # the hand's term joins the set's before the broadcast
        if self.w_inner is not None:
            if inner is None:
                raise ValueError("this stage scores with the set's own shape: pass inner")
            a = a + self.w_inner(inner)
        h = torch.relu(self.norm(a.unsqueeze(2) + self.w_cand(f_cand).unsqueeze(1) + self.w_geo(geo)))
        if self.w_gain is not None:
            h = h * (1.0 + self.w_gain(hand))[:, None, None, :]
        return self.out(h).squeeze(-1)

    def concatenated(self, f_set: torch.Tensor, f_cand: torch.Tensor, geo: torch.Tensor | None = None,
                     hand: torch.Tensor | None = None, inner: torch.Tensor | None = None) -> torch.Tensor:
        """The same logits from the materialised (B, K, M, (m + 1) C [+ 4 m + H [+ 2 m (m - 1)]]) concatenation
        (tests only)."""
        K, M = f_set.shape[1], f_cand.shape[1]
        parts = [f_set.unsqueeze(2).expand(-1, -1, M, -1), f_cand.unsqueeze(1).expand(-1, K, -1, -1)]
        weights = [self.w_set.weight, self.w_cand.weight]
        if self.w_geo is not None and self.w_hand is not None and geo is not None and hand is not None:
            parts += [geo, hand[:, None, None, :].expand(-1, K, M, -1)]
            weights += [self.w_geo.weight, self.w_hand.weight]
            if self.w_inner is not None and inner is not None:
                parts.append(inner.unsqueeze(2).expand(-1, -1, M, -1))
                weights.append(self.w_inner.weight)
        x = torch.cat(parts, -1)
        h = torch.relu(self.norm(x @ torch.cat(weights, dim=1).T + self.w_set.bias))
        if self.w_gain is not None and hand is not None:
            h = h * (1.0 + hand @ self.w_gain.weight.T)[:, None, None, :]
        return self.out(h).squeeze(-1)


def extension_sets(s1: torch.Tensor, prev: torch.Tensor) -> torch.Tensor:
    """The cloud-index sets of a later stage's list: s1 (B, K1) the stage-1 points, prev (B, K, n - 1) the
    kept sets as positions in S1 -> (B, K, K1, n), each kept set extended by every point of S1."""
    B, K, K1 = prev.shape[0], prev.shape[1], s1.shape[1]
    members = gather_rows(s1, prev).unsqueeze(2).expand(-1, -1, K1, -1)
    return torch.cat([members, s1.reshape(B, 1, K1, 1).expand(-1, K, -1, -1)], dim=-1)


#: Teacher forcing: (stage, candidate sets of its list) -> marks over the list, or None.
Forcing = Callable[[int, torch.Tensor], "torch.Tensor | None"]

#: How far a marked entry's logit is lifted for the choice of the kept entries (teacher forcing).
FORCE_LIFT = 1e6


def _top(logits: torch.Tensor, k: int, marked: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor]:
    """(scores, indices) of the top k of logits (B, M); marked (B, M) {0, 1} entries, where unmasked, are
    taken first. The scores are the logits themselves."""
    if marked is None:
        return torch.topk(logits, k, dim=-1)
    lift = torch.where(logits > MASKED_BELOW, marked.to(logits.dtype) * FORCE_LIFT, torch.zeros_like(logits))
    _, idx = torch.topk(logits + lift, k, dim=-1)
    return torch.gather(logits, 1, idx), idx


class PSSN(nn.Module):
    """Object encoder + N stages. ``forward`` returns a dict (shapes with B batch, L points):

    normals (B, L, 3) unit, predicted; logits1 (B, L); s1 (B, K1) cloud indices of S1; for n = 2..N:
    logits<n> (B, K_{n-1}, K1) masked logits of the extensions, prev<n> (B, K_{n-1}, n-1) positions in S1
    of the sets they extend; sets<n> (B, K_n, n) cloud indices and scores<n> (B, K_n) of the kept sets.
    ``sets``/``scores`` are the last stage's.
    """

    def __init__(self, cfg: PSSNConfig | None = None) -> None:
        super().__init__()
        self.cfg = cfg = cfg or PSSNConfig()
        C = cfg.encoder.feature_dim
        self.encoder = ObjectEncoder(cfg.encoder, cfg.normals_input)
        self.point_head = mlp([C, cfg.hidden, 1], last_act=False)
        self.normal_head = mlp([C, cfg.hidden, 3], last_act=False)
        self.stages = nn.ModuleList(SetStage(m, C, cfg.stage_width(m + 1), cfg.set_geometry, HAND_FEATURE_DIM,
                                             bool(cfg.set_geometry and cfg.set_shape))
                                    for m in range(1, cfg.n_fingers))

    def stage_modules(self, stage: int) -> list[nn.Module]:
        """The modules trained in ``stage`` (1: encoder, point and normal heads; n: stage n's scorer)."""
        if stage == 1:
            return [self.encoder, self.point_head, self.normal_head]
        return [self.stages[stage - 2]]

    def forward(self, points: torch.Tensor, centres: list[torch.Tensor], hand: torch.Tensor,
                stages: int | None = None, normals: torch.Tensor | None = None,
                force: Forcing | None = None) -> dict[str, torch.Tensor]:
        """points (B, L, 3) metres, centres per level (B, n_l) int64, hand (B, 768); ``stages`` stops after
        that many stages (training an early stage need not run the later ones); normals (B, L, 3) the
        cloud's unit normals, an input with ``cfg.normals_input`` (ignored without).

        force (training only, teacher forcing): ``force(n, sets)`` gets stage n's list as cloud-index sets --
        (B, L, 1) for stage 1, (B, K_{n-1}, K1, n) extensions after -- and returns None or a {0, 1} tensor of
        the list's shape without the last axis; marked entries (unmasked ones) are kept before any other,
        with their logits as scores. Training stage n forces the labelled positives into stages 1..n-1, so
        that stage n's list holds them (:func:`training.train_pssn.stage_loss`).
        """
        cfg = self.cfg
        F0 = self.encoder(points, centres, hand, normals)  # (B, L, C)
        predicted = self.normal_head(F0)
        predicted = predicted / predicted.norm(dim=-1, keepdim=True).clamp_min(1e-9)
        masks_n = normals if cfg.normals_input and normals is not None else predicted
        logits1 = self.point_head(F0).squeeze(-1)
        K1 = cfg.ks[0]
        B, L = logits1.shape
        marked1 = None
        if force is not None:  # stage 1's list: every point of the cloud
            marked1 = force(1, torch.arange(L, device=points.device).reshape(1, L, 1).expand(B, -1, -1))
        scores, s1 = _top(logits1, K1, marked1)  # (B, K1) best first
        F1, P1, N1 = gather(F0, s1), gather(points, s1), gather(masks_n, s1)
        # F1, P1, N1: the stage-1 points' features, positions and the normals the masks test (what a later stage
        # scores from; training.onpolicy keeps them to run the last stage alone)
        out = {"normals": predicted, "logits1": logits1, "s1": s1, "F1": F1, "P1": P1, "N1": N1}
        pos = torch.arange(K1, device=points.device)
        prev = pos.reshape(1, K1, 1).expand(B, -1, -1)  # stage 1's sets: the points of S1 themselves
        alive = torch.ones_like(scores, dtype=torch.bool)  # kept sets that passed every mask so far
        sets = s1.unsqueeze(-1)
        for i, stage in enumerate(self.stages[: None if stages is None else stages - 1]):
            n, K = i + 2, prev.shape[1]
            f_set = gather(F1, prev).reshape(B, K, -1)
            p_set, n_set = gather(P1, prev), gather(N1, prev)  # (B, K, n - 1, 3)
            geo = set_geometry(p_set, n_set, P1, N1) if cfg.set_geometry else None
            inner = inner_geometry(p_set, n_set) if stage.sees_shape else None
            logits = stage(f_set, F1, geo, hand, inner)  # (B, K, K1)
            ok = stage_mask(p_set, n_set, P1, N1, cfg)
            ok = ok & (pos.reshape(1, 1, K1) > prev[:, :, -1:])  # increasing positions: each set once
            ok = ok & alive.unsqueeze(-1)  # a set kept only to fill K (all masked) has no extensions
            logits = torch.where(ok, logits, torch.full_like(logits, MASKED_LOGIT))
            keep = min(cfg.ks[n - 1], K * K1)
            marked = None if force is None else force(n, extension_sets(s1, prev))
            scores, flat = _top(logits.reshape(B, -1), keep, None if marked is None else marked.reshape(B, -1))
            rows, cols = flat // K1, flat % K1
            prev_rows = torch.gather(prev, 1, rows.unsqueeze(-1).expand(-1, -1, n - 1))
            out[f"logits{n}"], out[f"prev{n}"] = logits, prev
            prev = torch.cat([prev_rows, cols.unsqueeze(-1)], dim=-1)  # (B, keep, n) positions in S1
            sets = gather_rows(s1, prev)
            alive = scores > MASKED_BELOW
            out[f"sets{n}"], out[f"scores{n}"] = sets, scores
        out["sets"], out["scores"] = sets, scores
        return out
