"""Closed-chain fingers: 4-bar linkage grippers from the procedural generator have 2 fingers with their
pads on the jaws; the rule finds every catalog hand's fingers by itself; the historical procedural
grippers are unchanged."""

from __future__ import annotations

import dataclasses
import hashlib

import numpy as np
import pytest

from unigrasp.hands.model import fingers as finger_rule
from unigrasp.hands.model.hand import Hand
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.model.options import HandOptions
from unigrasp.hands.sources.catalog import MissingPackageError, catalog, catalog_bundle
from unigrasp.hands.sources.linkage import generate_linkage_gripper, sample_linkage_spec
from unigrasp.hands.sources.procedural import generate_gripper, generate_grippers

LINKAGE_SEEDS = range(12)
#: sha256 over (name, URDF) of procedural grippers 0..299 of stream 0, recorded before linkage grippers
#: existed (the full 2000 were checked too: f7b97b37...).
DIGEST_300 = "46f2a007866720b68b469faf00c5e6b812a7f62c0b47974aa11e7e3058586f86"


def _linkage_hand(seed: int) -> Hand:
    name, urdf = generate_linkage_gripper(seed)
    return load_hand(urdf.encode(), HandOptions(name=name), filename=f"{name}.urdf")


@pytest.mark.parametrize("seed", LINKAGE_SEEDS)
def test_linkage_gripper_has_two_fingers_with_pads_on_the_jaws(seed: int) -> None:
    hand = _linkage_hand(seed)
    spec = sample_linkage_spec(seed)
    assert [f.tip_link for f in hand.fingers] == ["left_jaw", "right_jaw"]
    assert hand.dof == 1 and len(hand.joints) == 6
    lo, hi = spec.pad_box()
    for k in range(2):
        p, n = hand.tip_offsets[k], hand.tip_normals[k]
        assert p[0] == pytest.approx(hi[0], abs=1e-6)  # on the pad (URDF: 7 decimals)'s inner face
        assert lo[1] - 1e-6 <= p[1] <= hi[1] + 1e-6 and lo[2] - 1e-6 <= p[2] <= hi[2] + 1e-6
        assert n == pytest.approx([1.0, 0.0, 0.0], abs=1e-9)
    # the pads face each other and close from the open span to a small gap
    pts, nrm = hand.tip_frames(np.array([[hand.lower[0]], [hand.upper[0]]]))
    span = np.linalg.norm(pts[:, 0] - pts[:, 1], axis=1)
    assert span[0] == pytest.approx(spec.span(spec.lower), abs=1e-5) and span[1] < 0.02
    assert np.einsum("bi,bi->b", nrm[:, 0], nrm[:, 1]) == pytest.approx([-1.0, -1.0], abs=1e-9)


@pytest.mark.parametrize("seed", LINKAGE_SEEDS[:4])
def test_the_inner_knuckle_stays_pinned_to_the_jaw(seed: int) -> None:
    """The loop URDF cannot write closes at every configuration: a parallelogram."""
    hand, spec = _linkage_hand(seed), sample_linkage_spec(seed)
    x = np.linspace(hand.lower, hand.upper, 7)
    R, p = hand.link_poses(x)
    for side in ("left", "right"):
        ik, ij = hand.tree.link_index(f"{side}_inner_knuckle"), hand.tree.link_index(f"{side}_jaw")
        end = p[:, ik] + R[:, ik] @ np.array([0.0, 0.0, spec.knuckle])
        pin = p[:, ij] + R[:, ij] @ np.array([spec.spacing, 0.0, 0.0])
        assert np.abs(end - pin).max() < 1e-6


def test_without_the_linkage_rule_the_knuckles_were_fingers(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(finger_rule, "linkage_links", lambda *a: set())
    tips = {f.tip_link for f in _linkage_hand(0).fingers}
    assert tips == {"left_jaw", "right_jaw", "left_inner_knuckle", "right_inner_knuckle"}


@pytest.mark.parametrize("name", list(catalog()))
def test_catalog_fingers_are_found_without_naming_them(name: str) -> None:
    """The automatic rule gives every catalog hand the fingertips its entry names (in some order)."""
    entry = catalog()[name]
    try:
        bundle = catalog_bundle(name)
    except MissingPackageError as e:
        pytest.skip(str(e))
    options = dataclasses.replace(entry.options, fingers=None, finger_names=None, contact_frames={})
    hand = load_hand(bundle, options)
    assert sorted(f.tip_link for f in hand.fingers) == sorted(entry.options.fingers or ())


def test_historical_grippers_are_byte_identical_and_linkage_is_opt_in() -> None:
    h = hashlib.sha256()
    for name, urdf in generate_grippers(300):
        h.update(name.encode())
        h.update(urdf.encode())
    assert h.hexdigest() == DIGEST_300
    mixed = list(generate_grippers(40, linkage_share=0.3))
    assert mixed == list(generate_grippers(40, linkage_share=0.3))
    names = [n for n, _ in mixed]
    assert 4 <= sum(n.startswith("link_") for n in names) <= 25
    for i, (name, urdf) in enumerate(mixed):
        assert (name, urdf) == (generate_linkage_gripper(i) if name.startswith("link_") else generate_gripper(i))
