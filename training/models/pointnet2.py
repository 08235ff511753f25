"""Object encoder: PointNet++ (set abstraction + feature propagation) with the hand feature injected.

    points (B, L, 3) --SA x5--> (B, 4, 1024) + hand 768 --FP--> (B, 16, 256) + proj 256(hand) --FP x4-->
    (B, L, 64) + proj 64(hand) -> 1x1 convs 128 -> 64 = F0 (B, L, 64)

Farthest point sampling is computed outside the graph (numpy, :mod:`unigrasp.inference.sampling`) and its
indices are inputs: FPS is a sequential loop of hundreds of argmax steps, which would be an ONNX Loop (slow,
and awkward with dynamic L), while the library FPS takes about a millisecond. Neighbour search stays in the
graph: top-k over matmul-form squared distances, which exports to plain ONNX TopK/MatMul. The ball query
of the original becomes "the nsample nearest, those outside the radius replaced by the nearest one"
(the original padded a ball with its first member: the same grouping once max-pooled).
"""

from __future__ import annotations

import torch
from torch import nn

from training.models.config import HAND_FEATURE_DIM, ObjectEncoderConfig
from training.models.layers import gather, mlp, square_distances


class SetAbstraction(nn.Module):
    """One level: group ``nsample`` neighbours within ``radius`` of each sampled centre, MLP, max-pool.

    ``n_in`` is the number of points of the level below when it is fixed (None for the input cloud):
    a top-k cannot ask for more neighbours than there are points.
    """

    def __init__(self, radius: float, nsample: int, in_ch: int, widths: list[int], n_in: int | None) -> None:
        super().__init__()
        self.radius = radius
        self.k = nsample if n_in is None else min(nsample, n_in)
        self.mlp = mlp([in_ch + 3, *widths])

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor | None, centres: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """xyz (B, N, 3), feats (B, N, C) or None, centres (B, S) int64 -> xyz (B, S, 3), feats (B, S, C')."""
        new_xyz = gather(xyz, centres)
        d = square_distances(new_xyz, xyz)  # (B, S, N)
        neg, nn_idx = torch.topk(-d, self.k, dim=-1)  # nearest first
        nn_idx = torch.where(-neg > self.radius**2, nn_idx[..., :1], nn_idx)
        local = (gather(xyz, nn_idx) - new_xyz.unsqueeze(2)) / self.radius  # (B, S, k, 3), scale free
        x = local if feats is None else torch.cat([local, gather(feats, nn_idx)], dim=-1)
        return new_xyz, self.mlp(x).amax(dim=2)


class FeaturePropagation(nn.Module):
    """Interpolate coarse features to the finer points (inverse squared distance over 3 nearest), MLP."""

    def __init__(self, in_ch: int, widths: list[int], n_coarse: int) -> None:
        super().__init__()
        self.k = min(3, n_coarse)
        self.mlp = mlp([in_ch, *widths])

    def forward(self, xyz_fine: torch.Tensor, xyz_coarse: torch.Tensor, f_fine: torch.Tensor | None,
                f_coarse: torch.Tensor) -> torch.Tensor:
        """(B, N, 3), (B, S, 3), (B, N, C1) or None, (B, S, C2) -> (B, N, C')."""
        _, idx = torch.topk(-square_distances(xyz_fine, xyz_coarse), self.k, dim=-1)
        # The weights from the chosen neighbours' differences, not the matmul form: |a|^2 - 2 a.b + |b|^2
        # cancels at millimetre distances in float32 (relative error ~1e-4 on a 5 cm object), and 1 / d
        # passes that on to every later layer; the two runtimes round it differently.
        d = (gather(xyz_coarse, idx) - xyz_fine.unsqueeze(2)).square().sum(-1)  # (B, N, k)
        w = 1.0 / d.clamp_min(1e-10)
        w = w / w.sum(-1, keepdim=True)
        up = (gather(f_coarse, idx) * w.unsqueeze(-1)).sum(2)
        return self.mlp(up if f_fine is None else torch.cat([f_fine, up], dim=-1))


class ObjectEncoder(nn.Module):
    """points (B, L, 3) metres, centres: one (B, npoints[l]) index tensor per level (into the level below),
    hand (B, 768), and with ``normals_input`` the cloud's normals (B, L, 3) -> F0 (B, L, feature_dim)."""

    def __init__(self, cfg: ObjectEncoderConfig | None = None, normals_input: bool = False) -> None:
        super().__init__()
        self.cfg = cfg = cfg or ObjectEncoderConfig()
        self.normals_input = normals_input
        sa, ch, n_in = [], 3 if normals_input else 0, None
        for npoint, r, widths in zip(cfg.npoints, cfg.radii, cfg.sa_mlps, strict=True):
            sa.append(SetAbstraction(r, cfg.nsample, ch, widths, n_in))
            ch, n_in = widths[-1], npoint
        self.sa = nn.ModuleList(sa)
        sa_out = [w[-1] for w in cfg.sa_mlps]
        fp, up = [], sa_out[-1] + HAND_FEATURE_DIM  # the raw hand feature joins the coarsest level
        for level in range(len(cfg.npoints) - 1, -1, -1):  # FP into level-1 ... into the input cloud
            fine = sa_out[level - 1] if level > 0 else (3 if normals_input else 0)  # the cloud's own
            widths = cfg.fp_mlps[len(cfg.npoints) - 1 - level]
            fp.append(FeaturePropagation(fine + up, widths, cfg.npoints[level]))
            up = widths[-1] + (cfg.hand_mid if level == len(cfg.npoints) - 1 else 0)
        self.fp = nn.ModuleList(fp)
        self.hand_mid = mlp([HAND_FEATURE_DIM, cfg.hand_mid])
        self.hand_fine = mlp([HAND_FEATURE_DIM, cfg.hand_fine])
        self.head = mlp([cfg.fp_mlps[-1][-1] + cfg.hand_fine, cfg.feature_dim])

    def forward(self, points: torch.Tensor, centres: list[torch.Tensor], hand: torch.Tensor,
                normals: torch.Tensor | None = None) -> torch.Tensor:
        """normals (B, L, 3): the input cloud's, the first level's point features (with ``normals_input``)."""
        # Translation invariance: the object's centroid is the origin (metres are kept: radii are metric).
        xyz = points - points.mean(dim=1, keepdim=True)
        if self.normals_input and normals is None:
            raise ValueError("this encoder takes the cloud's normals as an input")
        levels: list[tuple[torch.Tensor, torch.Tensor | None]] = [(xyz, normals if self.normals_input else None)]
        for sa, c in zip(self.sa, centres, strict=True):
            levels.append(sa(levels[-1][0], levels[-1][1], c))
        f = levels[-1][1]
        assert f is not None
        f = torch.cat([f, hand.unsqueeze(1).expand(-1, f.shape[1], -1)], dim=-1)
        for i, fp in enumerate(self.fp):
            fine_xyz, fine_f = levels[-2 - i]
            f = fp(fine_xyz, levels[-1 - i][0], fine_f, f)
            if i == 0:
                f = torch.cat([f, self.hand_mid(hand).unsqueeze(1).expand(-1, f.shape[1], -1)], dim=-1)
        f = torch.cat([f, self.hand_fine(hand).unsqueeze(1).expand(-1, f.shape[1], -1)], dim=-1)
        return self.head(f)
