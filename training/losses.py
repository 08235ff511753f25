"""Losses: Chamfer (autoencoder), ListNet per stage (on logits), the normal loss; and stage labels.

ListNet (paper III-C): the target distribution is the labels normalised over the stage's list, the
prediction is the softmax of the *logits* over the same list (the original applied it to softmax
probabilities, a softmax of a softmax that flattens the ranking). Masked entries are not in the list.
A list without a positive gives no signal and counts zero.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial import cKDTree

from training.models.layers import square_distances
from unigrasp.inference.network_io import MASKED_BELOW


def _nearest(query: torch.Tensor, ref: torch.Tensor) -> torch.Tensor:
    """(B, N) int64: index of each query point's nearest point of ref, per batch item (exact, scipy's k-d
    tree; no gradient flows through the search)."""
    q, r = query.detach().cpu().numpy(), ref.detach().cpu().numpy()
    idx = np.stack([cKDTree(rb).query(qb)[1] for qb, rb in zip(q, r, strict=True)]).astype(np.int64)
    return torch.from_numpy(idx).to(query.device)


def chamfer(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """a : (B, N, 3), b : (B, M, 3) -> () mean over the batch of mean nearest squared distance both ways.

    The nearest neighbours come from a k-d tree and the distances from the gathered pairs: the same value
    and gradient as the dense (B, N, M) minimum (the gradient of a minimum is that of its argmin pair),
    35x faster at B = 16, N = M = 2048 on 2 cores (0.1 s against 3.6 s per forward and backward), where
    the dense form made a training step 4 s. :func:`chamfer_dense` is that form, for the tests.
    """
    ia, ib = _nearest(a, b), _nearest(b, a)
    na = (a - torch.gather(b, 1, ia[..., None].expand(-1, -1, 3))).pow(2).sum(-1)
    nb = (b - torch.gather(a, 1, ib[..., None].expand(-1, -1, 3))).pow(2).sum(-1)
    return (na.mean(dim=1) + nb.mean(dim=1)).mean()


def chamfer_dense(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """:func:`chamfer` from the full (B, N, M) squared-distance matrix."""
    d = square_distances(a, b)
    return (d.amin(dim=2).mean(dim=1) + d.amin(dim=1).mean(dim=1)).mean()


def listnet(logits: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
    """logits : (B, M) with masked entries at MASKED_LOGIT, labels : (B, M) {0, 1} -> () mean over lists
    that have a positive (0 when none has).

    -sum_j y_j / sum(y) * log softmax(logits)_j over the unmasked entries.
    """
    valid = logits > MASKED_BELOW
    y = labels.float() * valid
    z = torch.where(valid, logits, torch.full_like(logits, -1e4))  # finite, so 0 * log p stays 0
    logp = torch.log_softmax(z, dim=-1)
    npos = y.sum(-1)
    has = npos > 0
    per = -(y * logp).sum(-1) / npos.clamp_min(1.0)
    return (per * has).sum() / has.sum().clamp_min(1)


def normal_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """pred, target : (B, L, 3) unit -> () -sum_i n_hat_i . n_i per cloud, averaged over the batch
    (divided by L so that its scale does not depend on the cloud size; the minimum is -1)."""
    return -(pred * target).sum(-1).mean()


def encode_sets(sets: torch.Tensor, L: int) -> torch.Tensor:
    """Unordered sets of cloud indices (..., n) -> (...) int64 keys (sorted indices in base L)."""
    s, _ = torch.sort(sets, dim=-1)
    key = torch.zeros(s.shape[:-1], dtype=torch.int64, device=s.device)
    for i in range(s.shape[-1]):
        key = key * L + s[..., i]
    return key


def stage_labels(candidates: torch.Tensor, positives: torch.Tensor, L: int) -> torch.Tensor:
    """candidates : (..., n) cloud-index sets, positives : (P, n) the valid sets -> (...) {0, 1} float."""
    if positives.numel() == 0:
        return torch.zeros(candidates.shape[:-1], device=candidates.device)
    return torch.isin(encode_sets(candidates, L), encode_sets(positives, L)).float()
