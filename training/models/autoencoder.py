"""Gripper autoencoder (paper III-A): a PointNet encoder without transform modules and an FC decoder.

    cloud (B, L, 3) -> shared MLP 64-64-128-128-256-256 (1x1 convs) -> max over points -> code (B, 256)
    code -> FC 512 -> FC 1024 -> FC 2048 x 3 -> reconstruction (B, 2048, 3)

The hand feature of a hand is concat(mean, max, min) of the codes of its configurations (768-d).
"""

from __future__ import annotations

import itertools

import torch
from torch import nn

from training.models.config import AutoencoderConfig
from training.models.layers import mlp


class GripperEncoder(nn.Module):
    """PointNet encoder: clouds (B, L, 3) in metres, hand root frame -> codes (B, 256)."""

    def __init__(self, cfg: AutoencoderConfig) -> None:
        super().__init__()
        self.mlp = mlp([3, *cfg.encoder])

    def forward(self, clouds: torch.Tensor) -> torch.Tensor:
        return self.mlp(clouds).amax(dim=1)


def hand_feature(codes: torch.Tensor) -> torch.Tensor:
    """codes : (C, 256) of one hand's configurations -> (768,) = concat(mean, max, min)."""
    return torch.cat([codes.mean(0), codes.amax(0), codes.amin(0)])


class HandFeatureModel(nn.Module):
    """What ships as the gripper encoder: one hand's C configuration clouds (C, L, 3) -> (768,)."""

    def __init__(self, encoder: GripperEncoder) -> None:
        super().__init__()
        self.encoder = encoder

    def forward(self, clouds: torch.Tensor) -> torch.Tensor:
        return hand_feature(self.encoder(clouds))


class GripperAutoencoder(nn.Module):
    """Encoder + decoder; ``forward`` returns (reconstruction (B, n_points, 3), code (B, 256))."""

    def __init__(self, cfg: AutoencoderConfig | None = None) -> None:
        super().__init__()
        self.cfg = cfg or AutoencoderConfig()
        self.encoder = GripperEncoder(self.cfg)
        widths = [self.cfg.encoder[-1], *self.cfg.decoder]
        layers: list[nn.Module] = []
        for a, b in itertools.pairwise(widths):
            layers += [nn.Linear(a, b), nn.ReLU()]  # the paper: ReLU on the first two FC layers only
        layers.append(nn.Linear(widths[-1], self.cfg.n_points * 3))
        self.decoder = nn.Sequential(*layers)

    def forward(self, clouds: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        code = self.encoder(clouds)
        return self.decoder(code).reshape(-1, self.cfg.n_points, 3), code
