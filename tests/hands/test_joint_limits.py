"""Joint values stay within the description's limits: mimic followers included. A leader's range is
narrowed to what keeps its followers in their limits (with a warning), and a coupling that cannot is
refused with a message naming the joints."""

from __future__ import annotations

import numpy as np
import pytest
from lxml import etree

from unigrasp.errors import HandFormatError
from unigrasp.hands.model.hand import Hand
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.sources.catalog import catalog, load_catalog_hand
from unigrasp.hands.sources.procedural import generate_gripper


def _file_limits(hand: Hand) -> dict[str, tuple[float, float]]:
    """Each movable joint's <limit> as written in the URDF the loader built (read with lxml)."""
    out = {}
    for j in etree.fromstring(hand.urdf.encode()).findall("joint"):
        lim = j.find("limit")
        if j.get("type") in ("revolute", "prismatic") and lim is not None:
            out[j.get("name")] = (float(lim.get("lower", "0")), float(lim.get("upper", "0")))
    return out


def _check(hand: Hand) -> None:
    limits = _file_limits(hand)
    x = np.random.default_rng(0).uniform(hand.lower, hand.upper, (200, hand.dof))
    x = np.vstack([x, hand.lower, hand.upper, hand.held_away])
    q = hand.tree.full_q(x)
    for i, name in enumerate(hand.tree.joint_names):
        lo, hi = limits.get(name, (-np.inf, np.inf))
        if hi - lo < 1e-9:  # a follower written with 0 0 limits constrains nothing
            continue
        assert q[:, i].min() >= lo - 1e-9 and q[:, i].max() <= hi + 1e-9, (
            f"{hand.name}: {name} reaches [{q[:, i].min():.4f}, {q[:, i].max():.4f}], limits [{lo}, {hi}]")


@pytest.mark.parametrize("name", list(catalog()))
def test_catalog_joint_values_lie_within_the_file_limits(name: str) -> None:
    _check(load_catalog_hand(name))


def test_procedural_joint_values_lie_within_their_limits() -> None:
    for seed in range(0, 2000, 100):
        name, urdf = generate_gripper(seed)
        _check(load_hand(urdf.encode(), filename=f"{name}.urdf"))


def _two_jaws(offset: float, follower_limits: str) -> bytes:
    return f"""<?xml version="1.0"?>
<robot name="jaws">
  <link name="palm"><collision><geometry><box size="0.1 0.03 0.01"/></geometry></collision></link>
  <link name="l"><collision><origin xyz="0 0 0.03"/><geometry><box size="0.01 0.02 0.06"/></geometry></collision></link>
  <link name="r"><collision><origin xyz="0 0 0.03"/><geometry><box size="0.01 0.02 0.06"/></geometry></collision></link>
  <joint name="jl" type="prismatic"><parent link="palm"/><child link="l"/><origin xyz="-0.04 0 0.005"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="0.03" effort="1" velocity="1"/></joint>
  <joint name="jr" type="prismatic"><parent link="palm"/><child link="r"/><origin xyz="0.04 0 0.005"/>
    <axis xyz="-1 0 0"/><limit {follower_limits} effort="1" velocity="1"/>
    <mimic joint="jl" multiplier="1" offset="{offset}"/></joint>
</robot>
""".encode()


def test_a_leader_is_narrowed_to_keep_its_follower_in_limits() -> None:
    hand = load_hand(_two_jaws(0.0, 'lower="0" upper="0.02"'), filename="jaws.urdf")
    assert hand.upper[0] == pytest.approx(0.02) and hand.lower[0] == 0.0
    assert any("narrowed" in w and "jr" in w for w in hand.info["warnings"])  # type: ignore[union-attr]


def test_zero_limits_on_a_follower_constrain_nothing() -> None:
    hand = load_hand(_two_jaws(0.0, 'lower="0" upper="0"'), filename="jaws.urdf")
    assert hand.upper[0] == pytest.approx(0.03)


def test_a_coupling_that_always_leaves_the_limits_is_refused() -> None:
    with pytest.raises(HandFormatError, match=r"jr = 1 \* jl \+ 0.05 leaves jr's limits"):
        load_hand(_two_jaws(0.05, 'lower="0" upper="0.03"'), filename="jaws.urdf")
