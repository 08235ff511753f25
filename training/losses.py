"""Losses: Chamfer (autoencoder), ListNet per stage (on logits), the normal loss; and stage labels.

ListNet (paper III-C): the target distribution is the labels normalised over the stage's list, the
prediction is the softmax of the *logits* over the same list (the original applied it to softmax
probabilities, a softmax of a softmax that flattens the ranking). Masked entries are not in the list.
A list without a positive gives no signal and counts zero.
"""

from __future__ import annotations

import torch

from training.models.layers import square_distances
from unigrasp.inference.network_io import MASKED_BELOW


def chamfer(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """a : (B, N, 3), b : (B, M, 3) -> () mean over the batch of mean nearest squared distance both ways."""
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
