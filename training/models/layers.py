"""Building blocks shared by the models: shared MLPs, per-point normalisation, distances and gathers.

Why LayerNorm over channels (per point) and not BatchNorm: its output for a point depends on that
point's features alone, never on the other samples of the batch, the number of points L or the K of a
stage. A batch of one at serve time therefore gets exactly what it got in training (the original ran
BatchNorm in training mode at inference to hide the mismatch), and K may differ between training and
serving without shifting any statistics.
"""

from __future__ import annotations

import itertools

import torch
from torch import nn


def mlp(dims: list[int], *, last_act: bool = True) -> nn.Sequential:
    """A shared MLP over the last axis: Linear (= 1x1 conv) -> LayerNorm -> ReLU per layer.

    dims : [in, h1, ..., out]. With ``last_act`` False the last layer is a bare Linear (logits).
    """
    if len(dims) < 2:
        raise ValueError(f"an MLP needs at least an input and an output width, got {dims}")
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(itertools.pairwise(dims)):
        layers.append(nn.Linear(a, b))
        if last_act or i < len(dims) - 2:
            layers += [nn.LayerNorm(b), nn.ReLU()]
    return nn.Sequential(*layers)


def square_distances(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """a : (B, M, 3), b : (B, N, 3) -> (B, M, N) squared distances in matmul form.

    |a|^2 - 2 a.b + |b|^2 is one batched matmul (exports to ONNX MatMul, unlike cdist), clamped at 0
    against rounding.
    """
    d = (a * a).sum(-1, keepdim=True) - 2.0 * (a @ b.transpose(1, 2)) + (b * b).sum(-1).unsqueeze(1)
    return d.clamp_min(0.0)


def centred(ref: torch.Tensor, *others: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """ref : (B, M, 3) and others (B, ..., 3) moved by ref's centroid: ref first, then others.

    The set stages' tests and geometry are dot products between the kept sets' points and the candidates'
    (matmul form, never (K, M, 3) differences); about the candidates' centroid the points are within the
    object's extent, so |c|^2 + |p|^2 - 2 c.p loses about 1e-9 m^2 to float32 rounding, not the 1e-8 m^2
    of points a metre from the origin, against 3.6e-5 m^2 for the least side tested (6 mm).
    """
    o = ref.mean(dim=1, keepdim=True)  # (B, 1, 3)
    return (ref - o, *(x - o.reshape(o.shape[0], *([1] * (x.dim() - 2)), 3) for x in others))


def dot(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Dot products over the last axis, broadcast: (..., 3), (..., 3) -> (...)."""
    return (a * b).sum(-1)


def gather(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """x : (B, N, C), idx : (B, *S) int64 in [0, N) -> (B, *S, C) (rows of x picked per batch item)."""
    B, C = x.shape[0], x.shape[-1]
    flat = idx.reshape(B, -1)
    out = torch.gather(x, 1, flat.unsqueeze(-1).expand(-1, -1, C))
    return out.reshape(*idx.shape, C)


def gather_rows(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """x : (B, N), idx : (B, *S) int64 -> (B, *S) (scalars picked per batch item)."""
    B = x.shape[0]
    return torch.gather(x, 1, idx.reshape(B, -1)).reshape(idx.shape)
