"""The modules that are exported: thin wrappers giving the ONNX graphs flat, named inputs and outputs
(the contract in :mod:`unigrasp.inference.network_io`)."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from training.models.pssn import PSSN
from unigrasp.inference.network_io import NORMALS_INPUT, centre_names


def model_args(feeds: dict[str, np.ndarray]) -> tuple[torch.Tensor, list[torch.Tensor], torch.Tensor,
                                                     torch.Tensor | None]:
    """The feeds of a graph (:func:`unigrasp.inference.network_io.network_inputs`) as the PyTorch model's
    arguments: points, centres (per level), hand, normals (None when the feeds have none)."""
    t = {k: torch.from_numpy(v) for k, v in feeds.items()}
    levels = sum(1 for k in t if k.startswith("centres"))
    return t["points"], [t[n] for n in centre_names(levels)], t["hand"], t.get(NORMALS_INPUT)


class PSSNGraph(nn.Module):
    """points (B, L, 3), hand (B, 768), [point_normals (B, L, 3)], centres1..centres5 -> sets (B, K, n),
    scores (B, K), normals (B, L, 3), point_scores (B, L) (stage 1's logits)."""

    def __init__(self, model: PSSN) -> None:
        super().__init__()
        self.model = model

    def forward(self, points: torch.Tensor, hand: torch.Tensor, *rest: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """rest: (normals, centres...) for a network with ``normals_input``, else (centres...)."""
        normals, centres = (rest[0], rest[1:]) if self.model.cfg.normals_input else (None, rest)
        out = self.model(points, list(centres), hand, normals=normals)
        return out["sets"], out["scores"], out["normals"], out["logits1"]
