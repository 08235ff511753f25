"""The held-out real hands: installed vendor files loaded with default options (as an upload is: only a root
link where the hand is cut out of a robot), from their own files zipped as a user uploads them, the MJCF
ones' kinematics MuJoCo's on the same file (the URDF ones are checked against pinocchio in
test_kinematics.py), and kept out of every training configuration."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from training.data.config import load_config
from training.data.hands import load_dataset_hand
from unigrasp.errors import HandFormatError
from unigrasp.hands.model.description import resolve_joint_name
from unigrasp.hands.model.hand import Hand
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.sources.catalog import MissingPackageError, catalog, robosuite_grippers
from unigrasp.hands.sources.heldout import (
    HELD_OUT_HANDS,
    held_out_bundle,
    held_out_options,
    held_out_zip,
    load_held_out_hand,
)

CONFIGS = Path(__file__).resolve().parents[2] / "training" / "data" / "configs"

#: name -> (joints, tip links in the loader's order). Written out here, so a loader change that finds other
#: fingers fails a test.
EXPECTED = {
    "inspire-hand": (12, ("r_index_distal", "r_middle_distal", "r_pinky_distal", "r_ring_distal",
                          "r_thumb_distal")),
    "fourier-hand": (11, ("R_index_intermediate_link", "R_middle_intermediate_link", "R_pinky_intermediate_link",
                          "R_ring_intermediate_link", "R_thumb_distal_link")),
    "psyonic-hand": (6, ("Right_index_L2", "Right_middle_L2", "Right_pinky_L2", "Right_ring_L2", "Right_thumb_L2")),
    "g1-dex3-hand": (7, ("right_hand_index_1_link", "right_hand_middle_1_link", "right_hand_thumb_2_link")),
    "tiago-hand": (36, ("hand_index_flex_3_link", "hand_little_flex_3_link", "hand_middle_flex_3_link",
                        "hand_ring_flex_3_link", "hand_thumb_flex_2_link")),
}
MJCF = [n for n, h in HELD_OUT_HANDS.items() if h.package == "robosuite"]


def _hand(name: str) -> Hand:
    try:
        return load_held_out_hand(name)
    except MissingPackageError as e:
        pytest.skip(str(e))


@pytest.mark.parametrize("name", list(HELD_OUT_HANDS))
def test_held_out_hands_load_with_default_options(name: str) -> None:
    hand = _hand(name)
    dof, tips = EXPECTED[name]
    assert hand.name == name and hand.n_fingers == HELD_OUT_HANDS[name].fingers == len(tips)
    assert hand.dof == dof
    assert tuple(f.tip_link for f in hand.fingers) == tips
    assert name not in catalog()  # never a catalog hand, whose options someone chose
    assert load_dataset_hand(name) is hand  # the dataset builds and benchmarks resolve the name
    again = load_hand(held_out_zip(name), held_out_options(name), filename=f"{name}.zip")  # as uploaded
    assert again.dof == dof and tuple(f.tip_link for f in again.fingers) == tips
    x = np.random.default_rng(0).uniform(hand.lower, hand.upper, (3, hand.dof))
    np.testing.assert_allclose(again.tip_frames(x)[0], hand.tip_frames(x)[0], atol=1e-12)


def test_joints_moving_only_markers_are_held_at_their_lower_limit_quietly() -> None:
    """The TIAGo hand's three motor joints move 1 mm spheres and no surface sample: held away at their lower
    limits without numpy's empty-mean warnings (warnings are errors here)."""
    _hand("tiago-hand")
    hand = load_hand(held_out_bundle("tiago-hand"), held_out_options("tiago-hand"))  # a fresh hand: no cache
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        x = hand.held_away
    names = list(hand.tree.independent)
    for j in ("hand_thumb_joint", "hand_index_joint", "hand_mrl_joint"):
        assert x[names.index(j)] == hand.lower[names.index(j)]
    assert np.isfinite(x).all()


def test_a_mimic_tag_naming_two_hands_joints_takes_its_own_hands() -> None:
    """A robot with two hands whose mimic tags leave out the side prefix (the Alex humanoid's
    ``index_q1``): each follower takes the leader with its own prefix; with no such rule it stays refused."""
    names = {"Left_index_q1", "Right_index_q1"}
    assert resolve_joint_name("index_q1", names, "m", "Right_index_q2")[0] == "Right_index_q1"
    assert resolve_joint_name("index_q1", names, "m", "Left_index_q2")[0] == "Left_index_q1"
    with pytest.raises(HandFormatError, match="2 joints end with that name"):
        resolve_joint_name("index_q1", names, "m", "thumb_q2")
    with pytest.raises(HandFormatError, match="2 joints end with that name"):
        resolve_joint_name("index_q1", names, "m")


@pytest.mark.parametrize("name", MJCF)
def test_held_out_kinematics_match_mujoco_on_the_vendor_file(name: str) -> None:
    """Every link's pose relative to the root, at the limits and at random joint values, is MuJoCo's on the
    installed file itself (these files are complete MJCF scenes: nothing is fixed in memory)."""
    mujoco = pytest.importorskip("mujoco")
    hand = _hand(name)
    assert held_out_bundle(name).text == (robosuite_grippers(name) / HELD_OUT_HANDS[name].file).read_text()
    m = mujoco.MjModel.from_xml_path(str(robosuite_grippers(name) / HELD_OUT_HANDS[name].file))
    d = mujoco.MjData(m)

    def body(n: str) -> int:
        return int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n))

    t = hand.tree
    links = [n for n in t.link_names if body(n) >= 0]
    assert set(EXPECTED[name][1]) <= set(links)
    root = body(hand.palm_link) if body(hand.palm_link) > 0 else 1
    rng = np.random.default_rng(0)
    for x in np.vstack([t.lower, t.upper, rng.uniform(t.lower, t.upper, (4, t.dof))]):
        d.qpos[:] = m.qpos0
        for j, v in zip(t.joint_names, t.full_q(x[None])[0], strict=True):
            d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)]] = v
        mujoco.mj_kinematics(m, d)
        Rr, pr = d.xmat[root].reshape(3, 3), d.xpos[root]
        R, p = t.link_poses(x[None], np.array([t.link_index(n) for n in links]))
        for k, n in enumerate(links):
            np.testing.assert_allclose(R[0, k], Rr.T @ d.xmat[body(n)].reshape(3, 3), atol=1e-9, err_msg=n)
            np.testing.assert_allclose(p[0, k], Rr.T @ (d.xpos[body(n)] - pr), atol=1e-9, err_msg=n)


def test_no_training_config_uses_a_held_out_hand() -> None:
    """The held-out hands appear only as held-out hands of test builds: no configuration trains on them."""
    seen = []
    for path in sorted(CONFIGS.glob("*.yaml")):
        cfg = load_config(path)
        assert not set(cfg.train_hands) & set(HELD_OUT_HANDS), path.name
        if set(cfg.held_out_hands) & set(HELD_OUT_HANDS):
            assert cfg.train_objects == 0 and not cfg.test_with_train_hands, path.name
            seen.append(path.stem)
    assert seen == ["cpu-3f-heldout", "cpu-many-heldout", "cpu-many-heldout2"]
    mine = load_config(CONFIGS / "cpu-many-heldout.yaml")
    final = load_config(CONFIGS / "cpu-many-final.yaml")
    three = load_config(CONFIGS / "cpu-3f-heldout.yaml")
    later = load_config(CONFIGS / "cpu-many-heldout2.yaml")
    assert set(mine.held_out_hands) | set(three.held_out_hands) | set(later.held_out_hands) == set(HELD_OUT_HANDS)
    assert (later.test_objects, later.object_phase, later.scales, later.seed) == (
        final.test_objects, final.object_phase, final.scales, final.seed)
    assert (three.test_objects, three.object_phase, three.scales) == (final.test_objects, final.object_phase,
                                                                      final.scales)
    assert (mine.test_objects, mine.object_phase, mine.scales, mine.seed) == (
        final.test_objects, final.object_phase, final.scales, final.seed)


def test_unknown_hand_names_the_held_out_hands() -> None:
    with pytest.raises(ValueError, match="inspire-hand"):
        load_dataset_hand("no-such-hand")
    with pytest.raises(KeyError, match="fourier-hand"):
        held_out_bundle("no-such-hand")
