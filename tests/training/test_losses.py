"""ListNet on logits, the normal loss, Chamfer and the stage labels, on lists small enough to do by hand."""

from __future__ import annotations

import math

import pytest

torch = pytest.importorskip("torch")

from training.losses import chamfer, chamfer_dense, listnet, normal_loss, stage_labels  # noqa: E402
from unigrasp.inference.network_io import MASKED_LOGIT  # noqa: E402


def test_listnet_toy_list() -> None:
    logits = torch.tensor([[2.0, 0.0, -1.0]])
    labels = torch.tensor([[1.0, 0.0, 0.0]])
    want = -(2.0 - math.log(math.exp(2) + 1 + math.exp(-1)))
    assert float(listnet(logits, labels)) == pytest.approx(want, rel=1e-6)
    # two positives: the target is uniform over them
    two = torch.tensor([[1.0, 1.0, 0.0]])
    z = math.log(math.exp(2) + 1 + math.exp(-1))
    assert float(listnet(logits, two)) == pytest.approx(-0.5 * ((2 - z) + (0 - z)), rel=1e-6)


def test_listnet_ignores_masked_entries_and_lists_without_positives() -> None:
    logits = torch.tensor([[2.0, 0.0, MASKED_LOGIT], [1.0, 2.0, 3.0]])
    labels = torch.tensor([[1.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    want = -(2.0 - math.log(math.exp(2) + 1))  # the masked positive is not in the list; row 2 has none
    assert float(listnet(logits, labels)) == pytest.approx(want, rel=1e-6)
    assert float(listnet(logits[1:], labels[1:])) == 0.0


def test_listnet_gradient_raises_the_positive() -> None:
    logits = torch.zeros(1, 4, requires_grad=True)
    listnet(logits, torch.tensor([[0.0, 1.0, 0.0, 0.0]])).backward()
    g = logits.grad[0]
    assert g[1] < 0 and (g[[0, 2, 3]] > 0).all()


def test_normal_and_chamfer() -> None:
    n = torch.nn.functional.normalize(torch.randn(2, 50, 3), dim=-1)
    assert float(normal_loss(n, n)) == pytest.approx(-1.0, abs=1e-6)
    assert float(normal_loss(-n, n)) == pytest.approx(1.0, abs=1e-6)
    a = torch.rand(3, 40, 3)
    assert float(chamfer(a, a)) == pytest.approx(0.0, abs=1e-6)
    b = a[:, :1] + torch.tensor([0.0, 0.0, 0.1])  # one point 10 cm above the first
    d1 = ((a - b) ** 2).sum(-1).min(dim=1).values  # b's nearest in a
    d2 = ((a - b) ** 2).sum(-1).mean(dim=1)  # every point of a to b
    assert float(chamfer(a, b)) == pytest.approx(float((d1 + d2).mean()), rel=1e-4)


def test_stage_labels_are_order_free() -> None:
    cands = torch.tensor([[[3, 1], [1, 2], [2, 5]]])
    pos = torch.tensor([[1, 3], [5, 2]])
    assert stage_labels(cands, pos, 10).tolist() == [[1.0, 0.0, 1.0]]
    assert stage_labels(cands, torch.zeros(0, 2, dtype=torch.int64), 10).sum() == 0


def test_chamfer_by_nearest_neighbours_equals_the_dense_form() -> None:
    """Value and gradient of the k-d tree Chamfer equal the dense minimum's (both directions, uneven sizes)."""
    gen = torch.Generator().manual_seed(0)
    a = (torch.randn(3, 300, 3, generator=gen) * 0.05).requires_grad_(True)
    b = (torch.randn(3, 200, 3, generator=gen) * 0.05).requires_grad_(True)
    fast, dense = chamfer(a, b), chamfer_dense(a, b)
    assert fast.item() == pytest.approx(dense.item(), rel=1e-6)
    ga, gb = torch.autograd.grad(fast, (a, b))
    da, db = torch.autograd.grad(dense, (a, b))
    assert torch.allclose(ga, da, atol=1e-9) and torch.allclose(gb, db, atol=1e-9)
