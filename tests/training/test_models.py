"""The networks: shapes, the hand feature, batch independence, the split-weight form, the masks."""

from __future__ import annotations

import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from training.models.autoencoder import GripperAutoencoder, HandFeatureModel, hand_feature  # noqa: E402
from training.models.config import AutoencoderConfig, ObjectEncoderConfig, PSSNConfig  # noqa: E402
from training.models.masks import (  # noqa: E402
    apart_mask,
    loose_triangle_mask,
    pair_mask,
    spread_mask,
    stage_mask,
    triangle_mask,
)
from training.models.pointnet2 import ObjectEncoder  # noqa: E402
from training.models.pssn import PSSN, SetStage, inner_geometry, set_geometry  # noqa: E402
from unigrasp.inference.network_io import MASKED_BELOW, sample_centres  # noqa: E402


def _cloud(L: int, seed: int = 0) -> np.ndarray:
    """Points on a 4 x 6 x 8 cm box surface (metres)."""
    rng = np.random.default_rng(seed)
    p = rng.uniform(-1, 1, size=(L, 3))
    axis = rng.integers(0, 3, size=L)
    p[np.arange(L), axis] = np.sign(p[np.arange(L), axis])
    return (p * np.array([0.02, 0.03, 0.04])).astype(np.float32)


def _inputs(model: PSSN, B: int = 2, L: int = 1024):
    pts = [_cloud(L, s) for s in range(B)]
    cs = [sample_centres(p, model.cfg.encoder.npoints) for p in pts]
    centres = [torch.from_numpy(np.stack([c[i] for c in cs])) for i in range(len(cs[0]))]
    hand = torch.randn(B, 768, generator=torch.Generator().manual_seed(1))
    return torch.from_numpy(np.stack(pts)), centres, hand


def test_autoencoder_shapes_and_hand_feature() -> None:
    ae = GripperAutoencoder(AutoencoderConfig(n_points=256))
    x = torch.randn(5, 300, 3) * 0.05
    rec, code = ae(x)
    assert rec.shape == (5, 256, 3) and code.shape == (5, 256)
    f = HandFeatureModel(ae.encoder)(x)
    assert f.shape == (768,)
    assert torch.allclose(f[:256], code.mean(0), atol=1e-6)
    assert torch.allclose(f[256:512], code.amax(0)) and torch.allclose(f[512:], code.amin(0))
    assert torch.allclose(hand_feature(code[:1].repeat(3, 1)), torch.cat([code[0]] * 3), atol=1e-6)
    # the encoder widths of the paper: 64-64-128-128-256-256
    widths = [m.out_features for m in ae.encoder.mlp if isinstance(m, torch.nn.Linear)]
    assert widths == [64, 64, 128, 128, 256, 256]
    assert [m.out_features for m in ae.decoder if isinstance(m, torch.nn.Linear)] == [512, 1024, 256 * 3]


def test_object_encoder_is_batch_independent_and_translation_invariant() -> None:
    torch.manual_seed(0)
    enc = ObjectEncoder(ObjectEncoderConfig()).train()  # training mode on purpose: must equal eval
    model = PSSN(PSSNConfig(n_fingers=2, ks=[16]))
    pts, centres, hand = _inputs(model, B=3, L=700)
    both = enc(pts, centres, hand)
    assert both.shape == (3, 700, 64)
    one = enc(pts[1:2], [c[1:2] for c in centres], hand[1:2])
    assert torch.allclose(one[0], both[1], atol=1e-5)  # a batch of one = the same sample in a batch
    moved = enc(pts + torch.tensor([0.3, -0.2, 0.1]), centres, hand)
    assert torch.allclose(moved, both, atol=1e-4)


def test_split_weight_equals_concatenation() -> None:
    torch.manual_seed(0)
    for m in (1, 2, 4):
        stage = SetStage(m, 64, 64)
        f_set, f_cand = torch.randn(2, 7, m * 64), torch.randn(2, 11, 64)
        a, b = stage(f_set, f_cand), stage.concatenated(f_set, f_cand)
        assert a.shape == (2, 7, 11)
        assert torch.allclose(a, b, atol=1e-5), (a - b).abs().max()
        # with the sets' geometry and the hand feature, through their own slices of the first layer
        geo_stage = SetStage(m, 64, 64, geometry=True, hand_dim=768)
        geo, hand = torch.randn(2, 7, 11, 4 * m), torch.randn(2, 768)
        a, b = geo_stage(f_set, f_cand, geo, hand), geo_stage.concatenated(f_set, f_cand, geo, hand)
        assert torch.allclose(a, b, atol=1e-5), (a - b).abs().max()
        assert not torch.allclose(a, geo_stage(f_set, f_cand, geo, torch.zeros_like(hand)), atol=1e-3)
        with pytest.raises(ValueError, match="geometry"):
            geo_stage(f_set, f_cand)


def test_a_stage_that_sees_the_sets_shape_starts_as_one_without_and_equals_its_concatenation() -> None:
    torch.manual_seed(1)
    for m in (2, 3):
        plain = SetStage(m, 64, 64, geometry=True, hand_dim=768)
        shaped = SetStage(m, 64, 64, geometry=True, hand_dim=768, shape=True)
        assert shaped.sees_shape and not plain.sees_shape
        missing, unexpected = shaped.load_state_dict(plain.state_dict(), strict=False)
        assert sorted(missing) == ["w_gain.weight", "w_inner.weight"] and not unexpected
        f_set, f_cand = torch.randn(2, 7, m * 64), torch.randn(2, 11, 64)
        geo, hand = torch.randn(2, 7, 11, 4 * m), torch.randn(2, 768)
        inner = torch.randn(2, 7, 2 * m * (m - 1))
        before = plain(f_set, f_cand, geo, hand)
        assert torch.allclose(shaped(f_set, f_cand, geo, hand, inner), before, atol=1e-6)  # zero-initialised
        with torch.no_grad():
            shaped.w_inner.weight.normal_()  # type: ignore[union-attr]
            shaped.w_gain.weight.normal_(std=0.05)  # type: ignore[union-attr]
        a = shaped(f_set, f_cand, geo, hand, inner)
        assert not torch.allclose(a, before, atol=1e-3)
        assert torch.allclose(a, shaped.concatenated(f_set, f_cand, geo, hand, inner), atol=1e-4)
        with pytest.raises(ValueError, match="shape"):
            shaped(f_set, f_cand, geo, hand)
    assert not SetStage(1, 64, 64, geometry=True, hand_dim=768, shape=True).sees_shape  # a point has no shape


def test_inner_geometry_channels() -> None:
    # a pair 5 cm apart along x, normals facing away from each other: d = 0.5, n_i . n_j = -1, n_i . u = -1
    p = torch.tensor([[[[0.0, 0.0, 0.0], [0.05, 0.0, 0.0]]]])
    n = torch.tensor([[[[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]]])
    assert torch.allclose(inner_geometry(p, n)[0, 0], torch.tensor([0.5, -1.0, -1.0, 1.0]))
    tri = torch.randn(2, 5, 3, 3)
    assert inner_geometry(tri, tri).shape == (2, 5, 12)  # three pairs of a triplet


def test_a_network_that_sees_the_sets_shape_loads_one_that_does_not_and_scores_the_same() -> None:
    torch.manual_seed(4)
    cfg = PSSNConfig(n_fingers=3, ks=[16, 12, 6], set_geometry=True, masks="recall")
    old = PSSN(cfg).eval()
    new = PSSN(PSSNConfig(**{**cfg.__dict__, "set_shape": True})).eval()
    missing, unexpected = new.load_state_dict(old.state_dict(), strict=False)
    assert sorted(missing) == ["stages.1.w_gain.weight", "stages.1.w_inner.weight"] and not unexpected
    pts, centres, hand = _inputs(old)
    with torch.no_grad():
        a, b = old(pts, centres, hand), new(pts, centres, hand)
    assert torch.equal(a["sets"], b["sets"]) and torch.allclose(a["scores"], b["scores"], atol=1e-5)


def test_set_geometry_channels() -> None:
    # a pair 5 cm apart along x with opposing normals facing each other's point: d = 0.5, n_c . n_j = -1
    p_set = torch.tensor([[[[0.0, 0.0, 0.0]]]])
    n_set = torch.tensor([[[[-1.0, 0.0, 0.0]]]])
    p_cand, n_cand = torch.tensor([[[0.05, 0.0, 0.0]]]), torch.tensor([[[1.0, 0.0, 0.0]]])
    g = set_geometry(p_set, n_set, p_cand, n_cand)
    assert g.shape == (1, 1, 1, 4)
    assert torch.allclose(g[0, 0, 0], torch.tensor([0.5, -1.0, -1.0, 1.0]))


def _reference_tests(P: np.ndarray, N: np.ndarray, c: np.ndarray, nc: np.ndarray, cfg: PSSNConfig) -> dict:
    """The masks' and the geometry's tests for one set (m, 3) and one candidate, from differences in float64:
    name -> (value, margin to its threshold: how far a rounding error must move it to flip)."""
    s = math.sin(math.atan(cfg.mu))
    cmin = math.cos(math.radians(cfg.max_angle_deg))
    out: dict[str, tuple[bool, float]] = {}
    dist = [np.linalg.norm(c - p) for p in P]
    out["apart"] = (dist[0] > cfg.min_side_m, abs(dist[0] - cfg.min_side_m))
    if len(P) >= 3:
        g = P.mean(axis=0)
        away = float(nc @ (c - g))
        out["spread"] = (min(dist) > cfg.min_side_m and away > 0,
                         min(abs(min(dist) - cfg.min_side_m), abs(away)))
    if len(P) == 2:
        a, b = P
        na, nb = N
        tests = {}
        sides = [np.linalg.norm(b - a), np.linalg.norm(c - b), np.linalg.norm(a - c)]
        tests["sides"] = min(sides) - cfg.min_side_m
        for name, (x, y, z) in {"A": (a, b, c), "B": (b, c, a), "C": (c, a, b)}.items():
            cos = float((y - x) @ (z - x)) / (np.linalg.norm(y - x) * np.linalg.norm(z - x))
            tests[f"angle {name}"] = cos - cmin
        shape = min(tests.values())
        w = np.cross(b - a, c - a)
        u = w / np.linalg.norm(w)
        edges = [float(na @ (a - b)), float(na @ (a - c)), float(nb @ (b - a)), float(nb @ (b - c)),
                 float(nc @ (c - b)), float(nc @ (c - a))]
        cone = [s - abs(float(x @ u)) for x in (na, nb, nc)]
        gc = (a + b + c) / 3
        away = [float(na @ (a - gc)), float(nb @ (b - gc)), float(nc @ (c - gc))]
        paper = min(shape, *edges, *cone)
        loose = min(shape, *away)
        out["triangle"] = (paper > 0, abs(paper) if paper > 0 else min(abs(v) for v in [shape, *edges, *cone]))
        out["loose"] = (loose > 0, abs(loose) if loose > 0 else min(abs(v) for v in [shape, *away]))
    return out


@pytest.mark.parametrize("m", [1, 2, 3])
def test_matmul_form_masks_and_geometry_equal_the_difference_form(m: int) -> None:
    """The masks and set_geometry work with dot products about the candidates' centroid (matmul form); here
    each test is recomputed from the differences in float64, per (set, candidate), on a cloud a metre from
    the origin (where |c|^2 - 2 c.p + |p|^2 about the origin would lose millimetres): every verdict farther
    than 1e-6 from its threshold agrees, and so does the geometry."""
    rng = np.random.default_rng(m)
    cloud = (rng.normal(size=(60, 3)) * 0.012 + np.array([0.6, -0.5, 0.4])).astype(np.float32)
    normals = rng.normal(size=(60, 3))
    normals[:30] = cloud[:30] - cloud.mean(axis=0)  # half outward, as on a convex object
    normals = (normals / np.linalg.norm(normals, axis=1, keepdims=True)).astype(np.float32)
    sets = np.stack([rng.choice(60, size=m, replace=False) for _ in range(14)])
    cands = rng.choice(60, size=12, replace=False)
    cfg = PSSNConfig(n_fingers=max(3, m + 1))
    p_set, n_set = torch.from_numpy(cloud[sets])[None], torch.from_numpy(normals[sets])[None]
    p_c, n_c = torch.from_numpy(cloud[cands])[None], torch.from_numpy(normals[cands])[None]
    got = {"apart": apart_mask(p_set, p_c, cfg)}
    if m == 2:
        got["triangle"] = triangle_mask(p_set, n_set, p_c, n_c, cfg)
        got["loose"] = loose_triangle_mask(p_set, n_set, p_c, n_c, cfg)
    if m >= 3:
        got["spread"] = spread_mask(p_set, p_c, n_c, cfg)
    geo = set_geometry(p_set, n_set, p_c, n_c)[0].numpy()
    checked = {k: [0, 0] for k in got}
    for i, s in enumerate(sets):
        P, N = cloud[s].astype(np.float64), normals[s].astype(np.float64)
        for j, k in enumerate(cands):
            if k in s:  # a member as its own candidate: no triangle (the stages mask it by position)
                continue
            c, nc = cloud[k].astype(np.float64), normals[k].astype(np.float64)
            for name, (want, margin) in _reference_tests(P, N, c, nc, cfg).items():
                if margin > 1e-6:
                    assert bool(got[name][0, i, j]) == want, (name, i, j)
                    checked[name][int(want)] += 1
            for q, p in enumerate(P):
                d = np.linalg.norm(c - p)
                if d < 2e-3:
                    continue
                u = (c - p) / d
                ref = [d / 0.1, float(nc @ N[q]), float(N[q] @ u), float(nc @ u)]
                assert np.allclose(geo[i, j, 4 * q:4 * q + 4], ref, atol=2e-5), (i, j, q)
    for name, (fail, ok) in checked.items():  # both verdicts occur, or the comparison says little
        assert fail > 0 and ok > 0, (name, fail, ok)


@pytest.mark.parametrize("geometry", [False, True])
def test_teacher_forcing_keeps_the_marked_entries(geometry: bool) -> None:
    torch.manual_seed(3)
    model = PSSN(PSSNConfig(n_fingers=3, ks=[16, 12, 4], set_geometry=geometry)).eval()
    pts, centres, hand = _inputs(model)
    with torch.no_grad():
        free = model(pts, centres, hand)
    # stage 1: the three lowest-scored points; stage 2: every extension by the first of them
    low = torch.argsort(free["logits1"], dim=-1)[:, :3]  # (B, 3)

    def force(n: int, sets: torch.Tensor) -> torch.Tensor | None:
        if n == 1:
            return torch.zeros(sets.shape[:2]).scatter_(1, low, 1.0)
        if n == 2:
            return (sets[..., 1] == low[:, :1, None]).float()
        return None

    with torch.no_grad():
        out = model(pts, centres, hand, force=force)
    for b in range(2):
        assert set(low[b].tolist()) <= set(out["s1"][b].tolist())  # kept although scored last
        kept = out["sets2"][b][out["scores2"][b] > MASKED_BELOW]
        forced = (out["logits2"][b] > MASKED_BELOW) & (out["s1"][b][None, :] == low[b, 0])
        if forced.any():  # every unmasked extension by the forced point is kept before any other
            assert (kept[:, 1] == low[b, 0]).sum() == min(int(forced.sum()), 12)
    # the scores stay the logits: the forced points' stage-1 scores are their own
    assert torch.allclose(torch.gather(out["logits1"], 1, out["s1"]).sort(-1).values,
                          torch.gather(free["logits1"], 1, out["s1"]).sort(-1).values)


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_pssn_shapes_and_every_kept_set_is_distinct_and_passes_its_masks(n: int) -> None:
    torch.manual_seed(n)
    ks = [24, 40, 30, 20, 10][:n]
    model = PSSN(PSSNConfig(n_fingers=n, ks=ks)).eval()
    pts, centres, hand = _inputs(model)
    with torch.no_grad():
        out = model(pts, centres, hand)
    assert out["normals"].shape == (2, 1024, 3) and out["logits1"].shape == (2, 1024)
    assert torch.allclose(out["normals"].norm(dim=-1), torch.ones(2, 1024), atol=1e-5)
    assert out["s1"].shape == (2, ks[0])
    for s in range(2, n + 1):
        assert out[f"logits{s}"].shape == (2, ks[s - 2], ks[0]) if s > 2 else (2, ks[0], ks[0])
        assert out[f"sets{s}"].shape == (2, ks[s - 1], s)
    assert out["sets"].shape == (2, ks[-1], n)
    # scores best first; every unmasked set: distinct points, drawn from S1
    sc = out["scores"]
    assert (sc[:, :-1] >= sc[:, 1:]).all()
    nrm = out["normals"]
    for b in range(2):
        ok = sc[b] > MASKED_BELOW
        for st in out["sets"][b][ok]:
            assert len(set(st.tolist())) == n and set(st.tolist()) <= set(out["s1"][b].tolist())
            P, N = pts[b][st], nrm[b][st]
            if n == 2:
                assert float(N[0] @ N[1]) < -0.5
            if n >= 3:  # the triangle of the first three passed the triangle mask when it was kept
                d = torch.cdist(P[:3], P[:3])
                assert float(d[d > 0].min()) > 0.01


def test_ks_are_arguments_and_batch_of_one_equals_batch() -> None:
    torch.manual_seed(0)
    model = PSSN(PSSNConfig(n_fingers=3, ks=[16, 8, 4])).eval()
    pts, centres, hand = _inputs(model)
    with torch.no_grad():
        out = model(pts, centres, hand)
        one = model(pts[:1], [c[:1] for c in centres], hand[:1])
    assert out["sets"].shape == (2, 4, 3)
    assert torch.allclose(one["logits1"][0], out["logits1"][0], atol=1e-5)
    assert torch.equal(one["s1"][0], out["s1"][0])


def _tri(points, normals):
    p = torch.tensor(points, dtype=torch.float32)
    n = torch.nn.functional.normalize(torch.tensor(normals, dtype=torch.float32), dim=-1)
    return triangle_mask(p[None, None, :2], n[None, None, :2], p[None, 2:3], n[None, 2:3], PSSNConfig(n_fingers=3))


def test_triangle_mask_cases() -> None:
    r = 0.03
    ang = [math.radians(a) for a in (90, 210, 330)]
    P = [[r * math.cos(a), r * math.sin(a), 0.0] for a in ang]
    N = [[math.cos(a), math.sin(a), 0.0] for a in ang]  # outward, in the plane
    assert bool(_tri(P, N))
    assert not bool(_tri(P, [[-x for x in v] for v in N]))  # normals pointing into the triangle
    tilt = math.tan(math.radians(30))  # 30 deg out of the plane > atan(0.42) = 22.8 deg
    assert not bool(_tri(P, [[v[0], v[1], tilt] for v in N]))
    small = math.tan(math.radians(15))
    assert bool(_tri(P, [[v[0], v[1], small] for v in N]))
    tiny = [[0.002 * x for x in v] for v in N]  # sides of 3.5 mm
    assert not bool(_tri(tiny, N))
    # an angle of 150 degrees
    flat = [[-0.05, 0.0, 0.0], [0.05, 0.0, 0.0], [0.0, 0.0134, 0.0]]
    assert not bool(_tri(flat, [[-1, -0.2, 0], [1, -0.2, 0], [0, 1, 0]]))


def test_recall_masks_keep_a_two_against_one_grasp() -> None:
    """Two fingers on one face of a 6 cm box, the third opposite: a grasp the oracle accepts. The paper's
    masks drop it twice (the same-face pair does not oppose; the same-face normals lie along no edge and
    out of the contacts' plane); the "recall" masks keep it, and still drop normals that point inwards."""
    P = torch.tensor([[0.03, -0.015, 0.0], [0.03, 0.015, 0.01], [-0.03, 0.0, 0.005]])
    N = torch.tensor([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    paper, recall = PSSNConfig(n_fingers=3), PSSNConfig(n_fingers=3, masks="recall")
    first = (P[None, None, :1], N[None, None, :1], P[None, 1:2], N[None, 1:2])  # the same-face pair
    assert not bool(stage_mask(*first, paper)) and bool(stage_mask(*first, recall))
    tri = (P[None, None, :2], N[None, None, :2], P[None, 2:3], N[None, 2:3])
    assert not bool(stage_mask(*tri, paper)) and bool(stage_mask(*tri, recall))
    assert not bool(stage_mask(P[None, None, :2], -N[None, None, :2], P[None, 2:3], -N[None, 2:3], recall))
    near = (P[None, None, :1], N[None, None, :1], P[None, :1] + 0.004, N[None, 1:2])  # 7 mm apart
    assert not bool(stage_mask(*near, recall))
    # two contacts keep the opposing-normals test
    two = PSSNConfig(n_fingers=2, masks="recall")
    assert not bool(stage_mask(*first, two))
    with pytest.raises(ValueError, match="masks"):
        PSSNConfig(masks="none")


def test_pair_mask_needs_opposing_normals() -> None:
    a = torch.tensor([[[1.0, 0, 0], [0, 1.0, 0]]])
    b = torch.tensor([[[-1.0, 0, 0], [-0.4, 0.9165, 0]]])  # dots: -1, -0.4; 0, 0.9165
    m = pair_mask(a, b, PSSNConfig())
    assert m.tolist() == [[[True, False], [False, False]]]


def test_with_normals_as_input_the_masks_test_the_given_normals() -> None:
    """normals_input: the cloud's normals reach the first level and the masks. Normals that all point one
    way oppose nowhere, so every pair is masked; the box's own face normals let pairs through."""
    torch.manual_seed(0)
    model = PSSN(PSSNConfig(n_fingers=2, ks=[400, 64], normals_input=True)).eval()  # S1: half the cloud
    pts, centres, hand = _inputs(model, B=1, L=800)
    p = pts[0].numpy() / np.array([0.02, 0.03, 0.04], dtype=np.float32)
    face = np.argmax(np.abs(p), axis=1)
    n = np.zeros_like(p)
    n[np.arange(len(p)), face] = np.sign(p[np.arange(len(p)), face])  # outward face normals of the box
    with torch.no_grad():
        box = model(pts, centres, hand, normals=torch.from_numpy(n)[None])
        up = model(pts, centres, hand, normals=torch.tensor([0.0, 0.0, 1.0]).expand(1, 800, 3).contiguous())
        with pytest.raises(ValueError, match="normals"):
            model(pts, centres, hand)
    assert (up["scores"] <= MASKED_BELOW).all()
    assert (box["scores"] > MASKED_BELOW).any()
    assert not torch.allclose(box["logits1"], up["logits1"])  # and they are features of the encoder
