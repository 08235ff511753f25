"""training/grow.py: a network grown to more fingers keeps its stages' lists, and each added stage scores a set
as the stage it was made from scores the set without its last member."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")

from tests.training.test_widen import _inputs  # noqa: E402
from training.grow import grow_checkpoint, grow_state  # noqa: E402
from training.loop import Checkpoint, load_checkpoint  # noqa: E402
from training.models.config import PSSNConfig  # noqa: E402
from training.models.pssn import PSSN  # noqa: E402


def _net(n: int = 3, **kw) -> tuple[PSSN, PSSNConfig]:
    torch.manual_seed(n)
    cfg = PSSNConfig(n_fingers=n, ks=[48, 40, 12, 10, 8][:n], normals_input=True, set_geometry=True,
                     masks="recall", **kw)
    return PSSN(cfg).eval(), cfg


@pytest.mark.parametrize("fingers", [4, 5])
def test_a_grown_network_keeps_its_stages_lists(fingers: int) -> None:
    net, cfg = _net()
    state, grown_cfg = grow_state(net.state_dict(), cfg, fingers)
    assert grown_cfg.n_fingers == fingers and grown_cfg.ks == [48, 40, 12] + [12] * (fingers - 3)
    assert cfg.n_fingers == 3  # cfg itself unchanged
    grown = PSSN(grown_cfg).eval()
    grown.load_state_dict(state)  # strict: every parameter of every stage at its shape
    pts, centres, hand, normals = _inputs(net)
    with torch.no_grad():
        a = net(pts, centres, hand, normals=normals)
        b = grown(pts, centres, hand, normals=normals)
    for s in (2, 3):
        assert torch.equal(a[f"sets{s}"], b[f"sets{s}"])
        assert torch.allclose(a[f"scores{s}"], b[f"scores{s}"], atol=1e-6)
    assert b[f"sets{fingers}"].shape[-1] == fingers


def test_an_added_stage_scores_as_its_source_without_the_added_member() -> None:
    net, cfg = _net()
    state, grown_cfg = grow_state(net.state_dict(), cfg, 5)
    grown = PSSN(grown_cfg).eval()
    grown.load_state_dict(state)
    g = torch.Generator().manual_seed(1)
    C, K, M = cfg.encoder.feature_dim, 7, 9
    hand = torch.randn(2, 768, generator=g)
    for stage in (4, 5):
        m = stage - 1
        f_set, f_cand = torch.randn(2, K, m * C, generator=g), torch.randn(2, M, C, generator=g)
        geo = torch.randn(2, K, M, 4 * m, generator=g)
        with torch.no_grad():
            new = grown.stages[stage - 2](f_set, f_cand, geo, hand)
            old = grown.stages[stage - 3](f_set[..., : (m - 1) * C], f_cand, geo[..., : 4 * (m - 1)], hand)
        assert torch.allclose(new, old, atol=1e-5)
    # stage 4 is made from the trained stage 3, stage 5 from stage 4: both from the same weights here
    assert torch.equal(state["stages.3.w_cand.weight"], net.state_dict()["stages.1.w_cand.weight"])


def test_an_added_stage_can_leave_the_first_member_unseen_instead() -> None:
    net, cfg = _net()
    state, grown_cfg = grow_state(net.state_dict(), cfg, 4, unseen="first")
    grown = PSSN(grown_cfg).eval()
    grown.load_state_dict(state)
    g = torch.Generator().manual_seed(2)
    C = cfg.encoder.feature_dim
    f_set, f_cand = torch.randn(1, 5, 3 * C, generator=g), torch.randn(1, 6, C, generator=g)
    geo, hand = torch.randn(1, 5, 6, 12, generator=g), torch.randn(1, 768, generator=g)
    with torch.no_grad():
        new = grown.stages[2](f_set, f_cand, geo, hand)
        old = grown.stages[1](f_set[..., C:], f_cand, geo[..., 4:], hand)  # members 2 and 3 as 1 and 2
    assert torch.allclose(new, old, atol=1e-5)
    with pytest.raises(ValueError, match="unseen"):
        grow_state(net.state_dict(), cfg, 4, unseen="middle")


def test_first_rebuilds_later_stages_from_a_trained_one(tmp_path: Path) -> None:
    net, cfg = _net(5)
    with torch.no_grad():
        net.stages[2].w_set.weight.add_(1.0)  # "trained" stage 4
    state, same = grow_state(net.state_dict(), cfg, 5, first=5)
    assert same == cfg
    w4, w5 = state["stages.2.w_set.weight"], state["stages.3.w_set.weight"]
    assert torch.equal(w5[:, : w4.shape[1]], w4) and not w5[:, w4.shape[1]:].any()
    assert torch.equal(state["stages.2.w_set.weight"], net.state_dict()["stages.2.w_set.weight"])  # kept
    path = Checkpoint("pssn", {"name": "t", "model": dataclasses.asdict(cfg)}, net.state_dict()).save(tmp_path / "a.pt")
    ck = load_checkpoint(grow_checkpoint(path, tmp_path / "b.pt", 5, first=5), "pssn")
    assert "stages 5..5 rebuilt" in ck.config["grown_from"]
    PSSN(PSSNConfig(**ck.config["model"])).load_state_dict(ck.model)


def test_a_grown_checkpoint_loads_and_widths_follow(tmp_path: Path) -> None:
    net, cfg = _net(3, stage_hidden=[64, 80])
    path = Checkpoint("pssn", {"name": "t", "model": dataclasses.asdict(cfg)}, net.state_dict()).save(tmp_path / "a.pt")
    ck = load_checkpoint(grow_checkpoint(path, tmp_path / "b.pt", 4), "pssn")
    assert ck.config["model"]["n_fingers"] == 4 and ck.config["model"]["stage_hidden"] == [64, 80, 80]
    assert "3 -> 4 fingers" in ck.config["grown_from"]
    PSSN(PSSNConfig(**ck.config["model"])).load_state_dict(ck.model)  # strict


def test_what_cannot_be_grown_is_refused() -> None:
    net, cfg = _net()
    with pytest.raises(ValueError, match="fingers"):
        grow_state(net.state_dict(), cfg, 2)
    with pytest.raises(ValueError, match="first"):
        grow_state(net.state_dict(), cfg, 4, first=2)
    with pytest.raises(ValueError, match="first"):
        grow_state(net.state_dict(), cfg, 5, first=5)  # stage 4 does not exist yet
    shaped, scfg = _net(3, set_shape=True)
    with pytest.raises(ValueError, match="set_shape"):
        grow_state(shaped.state_dict(), scfg, 4)
