"""The modules that are exported: thin wrappers giving the ONNX graphs flat, named inputs and outputs
(the contract in :mod:`unigrasp.inference.network_io`)."""

from __future__ import annotations

import torch
from torch import nn

from training.models.pssn import PSSN


class PSSNGraph(nn.Module):
    """points (B, L, 3), hand (B, 768), [point_normals (B, L, 3)], centres1..centres5 -> sets (B, K, n),
    scores (B, K), normals (B, L, 3)."""

    def __init__(self, model: PSSN) -> None:
        super().__init__()
        self.model = model

    def forward(self, points: torch.Tensor, hand: torch.Tensor, *rest: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """rest: (normals, centres...) for a network with ``normals_input``, else (centres...)."""
        normals, centres = (rest[0], rest[1:]) if self.model.cfg.normals_input else (None, rest)
        out = self.model(points, list(centres), hand, normals=normals)
        return out["sets"], out["scores"], out["normals"]
