"""training/widen.py: a later stage made wider scores every set as before; the copies can be told apart."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from training.loop import Checkpoint, load_checkpoint  # noqa: E402
from training.models.config import PSSNConfig  # noqa: E402
from training.models.pssn import PSSN  # noqa: E402
from training.widen import widen_checkpoint, widen_state  # noqa: E402
from unigrasp.inference.network_io import sample_centres  # noqa: E402


def _inputs(model: PSSN, L: int = 600):
    rng = np.random.default_rng(0)
    p = rng.normal(size=(L, 3))
    p = (p / np.linalg.norm(p, axis=1, keepdims=True) * 0.04 + [0.5, 0.0, 0.3]).astype(np.float32)
    n = (p - p.mean(axis=0)) / np.linalg.norm(p - p.mean(axis=0), axis=1, keepdims=True)
    centres = [torch.from_numpy(c)[None] for c in sample_centres(p, model.cfg.encoder.npoints)]
    hand = torch.randn(1, 768, generator=torch.Generator().manual_seed(2))
    return torch.from_numpy(p)[None], centres, hand, torch.from_numpy(n.astype(np.float32))[None]


@pytest.mark.parametrize(("n", "stage", "shape"), [(3, 3, False), (3, 3, True), (3, 2, False), (2, 2, False)])
def test_a_widened_stage_scores_as_before(n: int, stage: int, shape: bool) -> None:
    torch.manual_seed(n + stage)
    cfg = PSSNConfig(n_fingers=n, ks=[48, 40, 12][:n], normals_input=True, set_geometry=True, masks="recall",
                     set_shape=shape)
    net = PSSN(cfg).eval()
    if shape:  # give the zero-initialised shape and gain terms weights of their own
        with torch.no_grad():
            for p in (net.stages[-1].w_inner.weight, net.stages[-1].w_gain.weight):
                p.normal_(0, 0.01)
    state, wide_cfg = widen_state(net.state_dict(), cfg, stage, 2)
    assert wide_cfg.stage_width(stage) == 2 * cfg.hidden and cfg.stage_hidden is None  # cfg itself unchanged
    wide = PSSN(wide_cfg).eval()
    wide.load_state_dict(state)  # strict: every parameter at its new shape
    pts, centres, hand, normals = _inputs(net)
    with torch.no_grad():
        a = net(pts, centres, hand, normals=normals)
        b = wide(pts, centres, hand, normals=normals)
    assert torch.equal(a["sets"], b["sets"])
    assert torch.allclose(a["scores"], b["scores"], atol=1e-5)
    assert torch.allclose(a[f"logits{stage}"], b[f"logits{stage}"], atol=1e-5)


def test_noise_tells_the_copies_apart_and_the_checkpoint_loads(tmp_path: Path) -> None:
    torch.manual_seed(0)
    cfg = PSSNConfig(n_fingers=3, ks=[48, 40, 12], normals_input=True, set_geometry=True, masks="recall")
    net = PSSN(cfg).eval()
    path = Checkpoint("pssn", {"name": "t", "model": dataclasses.asdict(cfg)}, net.state_dict()).save(tmp_path / "a.pt")
    out = widen_checkpoint(path, tmp_path / "b.pt", stage=3, factor=2, noise=0.05)
    ck = load_checkpoint(out, "pssn")
    assert ck.config["model"]["stage_hidden"] == [64, 128] and "widened_from" in ck.config
    wide = PSSN(PSSNConfig(**ck.config["model"])).eval()
    wide.load_state_dict(ck.model)
    w = wide.stages[1].w_set.weight
    assert not torch.equal(w[:64], w[64:])  # the copies differ, so their gradients will
    assert torch.equal(w[:64], net.stages[1].w_set.weight)  # the originals stay
    pts, centres, hand, normals = _inputs(net)
    with torch.no_grad():
        a, b = net(pts, centres, hand, normals=normals), wide(pts, centres, hand, normals=normals)
    assert torch.allclose(a["scores"], b["scores"], atol=0.2)  # close, not equal


def test_stage_widths_are_checked() -> None:
    with pytest.raises(ValueError, match="stage_hidden"):
        PSSNConfig(n_fingers=3, stage_hidden=[64])
    cfg = PSSNConfig(n_fingers=3)
    with pytest.raises(ValueError, match="later stage"):
        widen_state(PSSN(cfg).state_dict(), cfg, 1, 2)
    with pytest.raises(ValueError, match="factor"):
        widen_state(PSSN(cfg).state_dict(), cfg, 3, 1)
