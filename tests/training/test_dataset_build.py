"""The tiny config end to end: through Ray (local), resumed after an interruption, re-checked by the oracle,
and the schema 2 fields (per-hand proposals, origin, verified flags, relaxation witnesses)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import h5py
import numpy as np
import pytest

from training.data.build import build, plan
from training.data.card import write_card
from training.data.config import load_config
from training.data.generate import (
    HAND_ORIGINS,
    ORIGIN_HEURISTIC,
    ORIGIN_PROPOSAL,
    ORIGIN_SWEEP,
    SOURCE_ORACLE,
    SOURCE_RELAXED,
    TABLE,
    instance_key,
    pair_key,
)
from training.data.hands import load_dataset_hand, procedural_fingers
from training.data.samples import candidate_sets, index_samples, load_sample
from training.data.shards import SCHEMA_VERSION, read_shard, shard_problem
from unigrasp.constants import CONTACT_TOL_M, N_POINTS
from unigrasp.grasp.force_closure import force_closure
from unigrasp.grasp.ik import pad_offsets
from unigrasp.grasp.oracle import Cloud, validate

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "training" / "data" / "configs"


def _tiny(out: Path, **kw: object):
    return dataclasses.replace(load_config(CONFIGS / "tiny.yaml"), out=str(out), **kw)


@pytest.fixture(scope="module")
def ray_built(tmp_path_factory):
    pytest.importorskip("ray")
    cfg = _tiny(tmp_path_factory.mktemp("ray") / "tiny", workers=2)
    report = build(cfg, progress=False)
    return cfg, report


def _arrays(root: Path) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for p in sorted(root.rglob("*.h5")):
        with h5py.File(p) as f:
            f.visititems(lambda n, o, p=p: out.__setitem__(f"{p.relative_to(root)}:{n}", o[()])
                         if isinstance(o, h5py.Dataset) else None)
    return out


def test_configs_load_with_the_issue_hand_sets():
    for name in ("tiny", "cpu", "full"):
        cfg = load_config(CONFIGS / f"{name}.yaml")
        assert cfg.name == name and not set(cfg.train_hands) & set(cfg.held_out_hands)
    for name in ("cpu", "full"):
        cfg = load_config(CONFIGS / f"{name}.yaml")
        assert set(cfg.train_hands) == {"allegro-3f", "panda-hand", "wsg-50", "pr2-gripper", "robotiq-2f-140",
                                        "robotiq-3f", "jaco-3f"}
        assert set(cfg.held_out_hands) == {"robotiq-2f-85", "sawyer-gripper", "kinova-2f", "shadow-3f"}
        assert cfg.procedural_count >= 200
    cfg = load_config(CONFIGS / "tiny.yaml", {"checks_per_pair": "7", "address": "ray://h:1", "workers": "null"})
    assert (cfg.checks_per_pair, cfg.address, cfg.workers) == (7, "ray://h:1", None)
    with pytest.raises(ValueError, match="unknown config field"):
        load_config(CONFIGS / "tiny.yaml", {"nope": "1"})
    with pytest.raises(ValueError, match="held out"):
        dataclasses.replace(cfg, held_out_hands=["panda-hand"])


def test_plan_holds_held_out_hands_to_test_objects():
    instances, pairs = plan(load_config(CONFIGS / "cpu.yaml"))
    held = set(load_config(CONFIGS / "cpu.yaml").held_out_hands)
    assert {p.split for p in pairs if held & set(p.hands)} == {"test"}
    assert not {i.object_id for i in instances if i.split == "train"} & {i.object_id for i in instances
                                                                        if i.split == "test"}
    procedural = {h for p in pairs for h in p.hands if h.startswith("proc")}
    assert len(procedural) == 200  # every procedural gripper is used


def test_plan_keeps_the_procedural_grippers_of_the_finger_counts_asked():
    cfg = load_config(CONFIGS / "cpu-3f-wide.yaml")
    _, pairs = plan(cfg)
    procedural = {h for p in pairs for h in p.hands if h.startswith("proc")}
    counts = {len(load_dataset_hand(h).fingers) for h in sorted(procedural)[:6]}  # built from their URDFs
    assert counts == {3}
    assert {procedural_fingers(h) for h in procedural} == {3}
    everyone = {h for p in plan(dataclasses.replace(cfg, procedural_fingers=None))[1] for h in p.hands
                if h.startswith("proc")}
    assert procedural < everyone and {procedural_fingers(h) for h in everyone} == {2, 3}
    assert {p.split for p in pairs} == {"train"}  # test_objects: 0 builds no test instances
    with pytest.raises(ValueError, match="procedural_fingers"):
        dataclasses.replace(cfg, procedural_fingers=[])


def test_the_3_finger_test_build_holds_cpus_test_objects_and_more():
    """cpu-3f-test: only test instances, each with the 3-finger hands of `cpu`, on objects that include
    `cpu`'s own test objects (its cases are among the wider build's)."""
    wide = load_config(CONFIGS / "cpu-3f-test.yaml")
    cpu = load_config(CONFIGS / "cpu.yaml")
    instances, pairs = plan(wide)
    assert {i.split for i in instances} == {"test"} and len(instances) == 3 * wide.test_objects
    three = {h for h in [*cpu.train_hands, *cpu.held_out_hands] if len(load_dataset_hand(h).fingers) == 3}
    assert all(set(p.hands) == three for p in pairs)
    mine = {i.object_id for i in instances}
    assert {i.object_id for i in plan(cpu)[0] if i.split == "test"} <= mine


@pytest.mark.parametrize(("name", "smaller"), [("cpu-2f-test", "cpu"), ("cpu-many-test", "cpu-many-wide")])
def test_the_larger_choosing_builds_hold_the_smaller_ones_test_objects(name: str, smaller: str) -> None:
    """cpu-2f-test and cpu-many-test: cpu-3f-test's test objects (which hold `cpu`'s and `cpu-many-wide`'s) with
    the 2-finger hands of `cpu`, resp. the allegro and the Shadow; no training instances."""
    cfg = load_config(CONFIGS / f"{name}.yaml")
    instances, pairs = plan(cfg)
    assert {i.split for i in instances} == {"test"} and len(instances) == 3 * cfg.test_objects
    mine = {i.object_id for i in instances}
    assert mine == {i.object_id for i in plan(load_config(CONFIGS / "cpu-3f-test.yaml"))[0]}
    small = load_config(CONFIGS / f"{smaller}.yaml")
    assert {i.object_id for i in plan(small)[0] if i.split == "test"} <= mine
    if name == "cpu-2f-test":
        cpu = load_config(CONFIGS / "cpu.yaml")
        two = {h for h in [*cpu.train_hands, *cpu.held_out_hands] if len(load_dataset_hand(h).fingers) == 2}
        assert {h for p in pairs for h in p.hands} == two and set(cfg.held_out_hands) == set(cpu.held_out_hands) & two
    else:
        assert {h for p in pairs for h in p.hands} == {"allegro", "shadow"}


def test_the_final_test_build_shares_no_object_with_the_builds_that_chose_the_models():
    """cpu-final: cpu-3f-test's evenly spaced test ids moved 3 places (object_phase), so none of its objects is
    one that the 3-finger (cpu-3f-test) or 2-finger (cpu) candidates were chosen on; every cpu hand on each."""
    final = load_config(CONFIGS / "cpu-final.yaml")
    cpu = load_config(CONFIGS / "cpu.yaml")
    instances, pairs = plan(final)
    assert {i.split for i in instances} == {"test"} and len(instances) == 3 * final.test_objects
    mine = {i.object_id for i in instances}
    assert len(mine) == final.test_objects
    for other in (cpu, load_config(CONFIGS / "cpu-3f-test.yaml")):
        assert not mine & {i.object_id for i in plan(other)[0]}
    hands = {h for p in pairs for h in p.hands}
    assert hands == {*cpu.train_hands, *cpu.held_out_hands}
    assert [i.object_id for i in plan(dataclasses.replace(final, object_phase=0))[0]] == [
        i.object_id for i in plan(load_config(CONFIGS / "cpu-3f-test.yaml"))[0]]
    with pytest.raises(ValueError, match="object_phase"):
        dataclasses.replace(final, object_phase=-1)


def test_the_many_finger_final_build_shares_no_object_with_the_builds_before_it():
    """cpu-many-final: cpu-final's objects (none in cpu-many-wide, where the 4- and 5-finger networks were
    chosen), the allegro and the Shadow on each."""
    final = load_config(CONFIGS / "cpu-many-final.yaml")
    instances, pairs = plan(final)
    assert {i.split for i in instances} == {"test"} and len(instances) == 3 * final.test_objects
    mine = {i.object_id for i in instances}
    assert mine == {i.object_id for i in plan(load_config(CONFIGS / "cpu-final.yaml"))[0]}
    for other in ("cpu-many-wide", "cpu-many", "cpu", "cpu-3f-test", "cpu-many-test", "cpu-2f-test"):
        assert not mine & {i.object_id for i in plan(load_config(CONFIGS / f"{other}.yaml"))[0]}, other
    assert {h for p in pairs for h in p.hands} == {"allegro", "shadow"}


def test_tiny_through_ray(ray_built):
    cfg, report = ray_built
    assert report.workers.startswith("ray local") and not report.failed and not report.stopped_early
    assert report.computed == report.units == 9
    instances, pairs = plan(cfg)
    for u in instances:
        assert shard_problem(Path(u.path), "instance", instance_key(cfg), {"instance_id": u.instance_id}) is None
    for p in pairs:
        assert shard_problem(Path(p.path), "pair", pair_key(cfg)) is None
    again = build(cfg, progress=False)  # nothing is recomputed
    assert again.computed == 0 and again.done_before == 9
    _, card = write_card(Path(cfg.out))
    t = card["totals"]
    assert t["pairs"] == 11 and t["n_valid_checked"] > 0 and t["positives"] >= t["n_valid_checked"]
    assert card["size_bytes"] > 0 and card["wall_s"] > 0
    print(f"\ntiny card: {t['pairs']} pairs, {t['positives']} positives, audit agreement "
          f"{100 * card['agreement']:.1f} % of {t['audit']}")


def test_interrupted_serial_build_resumes_to_the_same_arrays(ray_built, tmp_path):
    cfg_ray, _ = ray_built
    cfg = _tiny(tmp_path / "tiny", workers=0)
    first = build(cfg, limit=4, progress=False)  # the "crash": stopped after 4 of 9 units
    assert first.stopped_early and first.computed == 4
    instances, pairs = plan(cfg)
    done = [Path(u.path) for u in [*instances, *pairs] if Path(u.path).is_file()]
    assert len(done) == 4
    # damage: a shard cut in half, a temp file of a write that never finished, a shard of an older schema
    data = done[0].read_bytes()
    done[0].write_bytes(data[: len(data) // 2])
    (done[1].parent / f".{done[1].name}.tmp-999-deadbeef").write_bytes(b"partial")
    with h5py.File(done[2], "a") as f:
        f.attrs["schema_version"] = 0
    second = build(cfg, progress=False)
    assert not second.failed and second.computed == 5 + 2 and second.done_before == 2
    assert set(second.redone) == {str(done[0]), str(done[2])}
    assert not list(Path(cfg.out).rglob("*.tmp-*"))
    a, b = _arrays(Path(cfg_ray.out)), _arrays(Path(cfg.out))
    assert a.keys() == b.keys() and len(a) > 50
    for key in a:  # serial (resumed) == Ray (uninterrupted), array for array, bit for bit
        assert a[key].dtype == b[key].dtype and a[key].tobytes() == b[key].tobytes(), key


def _pair_shards(cfg):
    root = Path(cfg.out)
    for p in sorted((root / "pairs").rglob("*.h5")):
        pair = read_shard(p)
        inst = read_shard(root / "instances" / pair["split"] / f"{pair['instance_id']}.h5")
        yield inst, pair


def test_every_stored_valid_set_passes_the_oracle_again(ray_built):
    cfg, _ = ray_built
    n = 0
    for inst, pair in _pair_shards(cfg):
        cloud = Cloud(inst["points"], inst["normals"])
        for name in pair["hands"]:
            h, hand = pair[name], load_dataset_hand(name)
            v = h["valid"]
            sets = candidate_sets(inst["fc"][f"k{h['k']}"]["sets"], h, h["k"])
            assert len(inst["points"]) == N_POINTS and h["label"].shape == (len(sets),) == (h["n_candidates"],)
            np.testing.assert_array_equal(sets[v["rows"]], v["sets"])
            assert (h["label"][v["rows"]] == 1).all() and (h["source"][v["rows"]] == SOURCE_ORACLE).all()
            if not len(v["sets"]):
                continue
            verdict = validate(hand, cloud, v["sets"], support_plane=TABLE, seed=h["oracle_seed"])
            assert verdict.valid.all(), (inst["instance_id"], name)
            # the stored IK solution itself puts finger i's touching pad point (the contact offset, with
            # pad 1 the distal one, with pad 2 the rolled tip's) within 5 mm of contact assignment[i]
            Rl, pl = hand.tree.link_poses(v["x"], hand.tip_links)
            offsets = np.stack([pad_offsets(hand, int(pad)) for pad in v["pad"]]).reshape(-1, hand.n_fingers, 3)
            p = np.einsum("bkij,bkj->bki", Rl, offsets) + pl
            tips = np.einsum("bij,bkj->bki", v["R"], p) + v["t"][:, None]
            contacts = cloud.points[np.take_along_axis(v["sets"], v["assignment"], axis=1)]
            assert np.linalg.norm(tips - contacts, axis=-1).max() <= CONTACT_TOL_M + 1e-9
            n += len(v["sets"])
    assert n > 10


def test_relaxed_labels_agree_with_the_oracle(ray_built):
    """Re-check a sample of never-checked candidates (beyond the build's own audit) and report the agreement.

    A floor, not a target: the relaxation's negatives are its weak labels (a set far from every stored valid
    set may still be valid), and since the IK may touch with the pads' distal points (labels revision 3) the
    oracle accepts many more sets near the table: on this tiny build every disagreement is a relaxation
    negative the oracle finds valid (65 % agreement; 72 % before; the cpu build's audit: 81.7 %, card). Since
    round tips may roll (labels revision 6) it accepts more again: 57 % here. Training keeps the oracle's
    labels only for that reason."""
    cfg, _ = ray_built
    rng = np.random.default_rng(7)
    agree = total = 0
    for inst, pair in _pair_shards(cfg):
        cloud = Cloud(inst["points"], inst["normals"])
        for name in pair["hands"]:
            h = pair[name]
            rows = np.setdiff1d(np.flatnonzero(h["source"] == SOURCE_RELAXED), h["audit"]["rows"])
            if not len(rows):
                continue
            rows = np.sort(rng.choice(rows, min(6, len(rows)), replace=False))
            sets = candidate_sets(inst["fc"][f"k{h['k']}"]["sets"], h, h["k"])[rows]
            v = validate(load_dataset_hand(name), cloud, sets, support_plane=TABLE, seed=1)
            agree += int((v.valid == h["label"][rows].astype(bool)).sum())
            total += len(rows)
    print(f"\nrelaxation vs oracle on {total} unchecked candidates: {100 * agree / total:.1f} % agree")
    assert total >= 40 and agree / total >= 0.5


def test_schema_2_round_trip(ray_built):
    """Per hand: the instance's heuristic rows then the hand's proposals; origin, label, source, verified for
    every row; nothing the oracle did not check is marked verified; relaxation positives name their witness."""
    cfg, _ = ray_built
    checked_proposals = valid_proposals = relaxed_positives = sweeps = 0
    for inst, pair in _pair_shards(cfg):
        assert pair["schema_version"] == SCHEMA_VERSION == 2
        cloud = Cloud(inst["points"], inst["normals"])
        for name in pair["hands"]:
            h, k = pair[name], pair[name]["k"]
            heur = inst["fc"][f"k{k}"]["sets"]
            sets = candidate_sets(heur, h, k)
            n = len(sets)
            assert h["n_heuristic"] == len(heur) and h["n_proposals"] == len(h["extra"]["sets"])  # k <= 3
            assert h["n_candidates"] == n == h["n_heuristic"] + h["n_proposals"]
            for field in ("origin", "label", "source", "verified"):
                assert h[field].shape == (n,) and h[field].dtype == np.uint8, field
            assert (h["origin"][: len(heur)] == ORIGIN_HEURISTIC).all()
            assert np.isin(h["origin"][len(heur):], HAND_ORIGINS).all()  # proposals; sweeps for 3 fingers
            assert k >= 3 or not (h["origin"] == ORIGIN_SWEEP).any()
            assert h["n_sweeps"] == int((h["origin"] == ORIGIN_SWEEP).sum())
            sweeps += h["n_sweeps"]
            extra = h["extra"]["sets"]
            if len(extra):  # the proposals are in force closure and none is a heuristic row
                ok, _ = force_closure(cloud.points[extra], cloud.normals[extra], centroid=cloud.centroid,
                                      radius=cloud.radius)
                assert ok.all() and h["extra"]["quality"].shape == (len(extra),)
                assert not {tuple(r) for r in np.sort(extra, axis=1)} & {tuple(r) for r in heur}
            np.testing.assert_array_equal(h["verified"], h["source"] == SOURCE_ORACLE)
            is_prop = np.isin(h["origin"], HAND_ORIGINS)
            checked = h["source"] == SOURCE_ORACLE
            assert h["n_checked_proposals"] == int((checked & is_prop).sum())
            assert h["n_valid_checked_proposals"] == int((checked & is_prop & (h["label"] == 1)).sum())
            checked_proposals += h["n_checked_proposals"]
            valid_proposals += h["n_valid_checked_proposals"]
            # relaxation positives: label 1, not verified, each within 5 mm of the stored valid set it names
            rp = h["relaxed_positive"]
            relaxed = (h["label"] == 1) & (h["source"] == SOURCE_RELAXED)
            np.testing.assert_array_equal(rp["rows"], np.flatnonzero(relaxed))
            assert (h["verified"][rp["rows"]] == 0).all()
            if len(rp["rows"]):
                P, V = cloud.points[sets[rp["rows"]]], cloud.points[h["valid"]["sets"][rp["witness"]]]
                d = np.linalg.norm(P[:, :, None] - V[:, None], axis=-1)  # (R, k, k): any point matching
                assert (d.min(axis=2).max(axis=1) <= cfg.relax_tol_m + 1e-9).all()
                relaxed_positives += len(rp["rows"])
    assert checked_proposals > 10 and valid_proposals > 0
    assert sweeps > 0  # the 3-finger hands' closing sweeps are among their candidates
    print(f"\nproposals: {valid_proposals} valid of {checked_proposals} checked; {relaxed_positives} relaxation "
          "positives (unverified)")
    # The reader: every positive, or only those the oracle verified
    refs = index_samples(Path(cfg.out), "train")
    assert refs
    for ref in refs[:4]:
        full, strict = load_sample(ref), load_sample(ref, verified_only=True)
        assert [p.shape[1] for p in full.positives] == [p.shape[1] for p in strict.positives]
        for a, b in zip(full.positives[1:], strict.positives[1:], strict=True):
            assert {tuple(r) for r in b} <= {tuple(r) for r in a}  # verified positives are among all positives
    strict_refs = index_samples(Path(cfg.out), "train", verified_only=True)
    assert strict_refs and set(strict_refs) <= set(refs)  # samples with a checked positive, for training
    for ref in strict_refs[:4]:
        assert len(load_sample(ref, verified_only=True).positives[-1])
    # positive_pads: the verified positives of the pad kinds asked, read from the shard's valid/pad
    for ref in strict_refs[:6]:
        with h5py.File(ref.pair_path, "r") as f, h5py.File(ref.instance_path, "r") as fi:
            g = f[ref.hand]
            sets = candidate_sets(fi[f"fc/k{ref.n_fingers}/sets"][()], g, ref.n_fingers)
            rows = np.flatnonzero((g["label"][()] == 1) & (g["verified"][()] == 1))
            failed = np.flatnonzero((g["label"][()] == 0) & (g["verified"][()] == 1))
            stored = dict(zip(g["valid"]["rows"][()].tolist(), g["valid"]["pad"][()].tolist(), strict=True))
        whole = load_sample(ref, verified_only=True)
        strict = whole.positives[-1]
        # the negatives: the candidate rows the oracle checked and found invalid, none of them a positive
        assert whole.negatives is not None
        assert {tuple(r) for r in whole.negatives.tolist()} == {tuple(r) for r in sets[failed].tolist()}
        assert not {tuple(sorted(r)) for r in whole.negatives.tolist()} & {tuple(sorted(r)) for r in strict.tolist()}
        assert load_sample(ref).negatives is not None and not len(load_sample(ref).negatives)  # type: ignore[arg-type]
        for pads in [(0,), (1, 2), (0, 1, 2)]:
            kept = load_sample(ref, verified_only=True, pads=pads).positives[-1]
            want = {tuple(sorted(sets[r])) for r in rows if stored.get(int(r), -1) in pads}
            assert {tuple(sorted(r)) for r in kept} == want
            assert {tuple(r) for r in kept} <= {tuple(r) for r in strict}
        assert (ref in index_samples(Path(cfg.out), "train", verified_only=True, pads=(2,))) == any(
            stored.get(int(r), -1) == 2 for r in rows)
    with pytest.raises(ValueError, match="verified_only"):
        load_sample(strict_refs[0], pads=(0,))


def test_four_fingers_get_proposals_and_drawn_sets(ray_built, tmp_path, monkeypatch):
    """Beyond the paper's heuristics (4 and 5 fingers) a hand's rows are its proposals and uniformly drawn sets
    (origin 1 and 2), written and read back in schema 2."""
    from training.data.generate import ORIGIN_RANDOM, hand_tree
    from training.data.shards import write_shard

    cfg, _ = ray_built
    cfg = dataclasses.replace(cfg, max_triplets=300, checks_per_pair=8, audit_per_pair=4)
    # The schema is the claim here, not the table: the allegro takes none of the tiny build's proposals from
    # above the table (unigrasp.grasp.proposals drops them), so its table test is widened to keep them.
    monkeypatch.setattr("unigrasp.grasp.proposals.TABLE_SLACK_M", 1.0)
    inst_path = sorted((Path(cfg.out) / "instances" / "test").glob("*.h5"))[0]
    inst = read_shard(inst_path)
    h = hand_tree(cfg, inst, "allegro")
    assert h["k"] == 4 and h["n_heuristic"] == 0 and h["n_candidates"] == len(h["extra"]["sets"]) > 0
    counts = np.bincount(h["origin"], minlength=3)
    assert counts[ORIGIN_HEURISTIC] == 0 and counts[ORIGIN_PROPOSAL] + h["n_sweeps"] == h["n_proposals"] > 0
    assert counts[ORIGIN_RANDOM] > 0 and h["n_checked_proposals"] > 0
    assert h["extra"]["sets"].shape[1] == 4 and (np.diff(np.sort(h["extra"]["sets"], 1), axis=1) > 0).all()
    pair = write_shard(tmp_path / "pairs" / "test" / inst["instance_id"] / "g000.h5", "pair", "k",
                       {"instance_id": inst["instance_id"], "hands": ["allegro"], "split": "test", "allegro": h})
    (tmp_path / "instances" / "test").mkdir(parents=True)
    (tmp_path / "instances" / "test" / inst_path.name).write_bytes(inst_path.read_bytes())
    refs = index_samples(tmp_path, "test", 4)
    if h["label"].any():  # a sample only when some set is positive
        sample = load_sample(refs[0], verified_only=True)
        assert [p.shape[1] for p in sample.positives] == [1, 2, 3, 4]
    assert read_shard(pair)["allegro"]["origin"].tolist() == h["origin"].tolist()


def test_more_sweeps_per_pair_add_sweep_sets_and_key_the_shards(ray_built):
    """sweeps_per_pair: the first sweep is the one a build without the field draws (its shards keep their
    keys), further ones add sets of their own; a value other than 1 keys the shards."""
    from training.data.generate import ORIGIN_SWEEP, hand_candidates, pair_key

    cfg, _ = ray_built
    inst = read_shard(sorted((Path(cfg.out) / "instances" / "test").glob("*.h5"))[0])
    hand = load_dataset_hand("allegro")
    three = dataclasses.replace(cfg, sweeps_per_pair=3)
    _, one = hand_candidates(inst, hand, 4, cfg, 7)
    _, more = hand_candidates(inst, hand, 4, three, 7)
    swept_one = {tuple(r) for r in one["sets"][one["origin"] == ORIGIN_SWEEP].tolist()}
    swept_more = {tuple(r) for r in more["sets"][more["origin"] == ORIGIN_SWEEP].tolist()}
    assert swept_one < swept_more
    assert pair_key(three) != pair_key(cfg) == pair_key(dataclasses.replace(cfg, sweeps_per_pair=1))
    with pytest.raises(ValueError, match="sweeps_per_pair"):
        dataclasses.replace(cfg, sweeps_per_pair=0)


def test_cli_card_and_render(ray_built, tmp_path):
    from typer.testing import CliRunner

    from unigrasp.cli import app

    cfg, _ = ray_built
    runner = CliRunner()
    res = runner.invoke(app, ["dataset", "card", cfg.out, "-o", str(tmp_path / "card.md")])
    assert res.exit_code == 0, res.output
    text = (tmp_path / "card.md").read_text()
    assert "agreement with the oracle" in text and "| train | panda-hand |" in text
    res = runner.invoke(app, ["dataset", "render", cfg.out, "--sample", "1", "-o", str(tmp_path / "png")])
    assert res.exit_code == 0, res.output
    assert [p.suffix for p in (tmp_path / "png").iterdir()] == [".png"]
    res = runner.invoke(app, ["dataset", "build", "-c", str(CONFIGS / "tiny.yaml"), "--set", "bogus=1"])
    assert res.exit_code == 2 and "unknown config field" in res.output
