"""benchmarks/accuracy.py's served rows: the sets the service verifies first, built with the service's code."""

from __future__ import annotations

import numpy as np
import trimesh

from benchmarks.accuracy import served_first
from training.data.generate import TABLE
from unigrasp.grasp.baseline import Ranking, rank_baseline
from unigrasp.grasp.oracle import Cloud
from unigrasp.grasp.reach import in_shape_order
from unigrasp.grasp.verify import clears_support, closure_of
from unigrasp.hands.sources.catalog import load_catalog_hand
from unigrasp.inference.hands import prepare_hand


def test_the_served_list_is_the_networks_fitting_sets_then_the_baselines_others() -> None:
    mesh = trimesh.creation.box(extents=(0.06, 0.05, 0.08))
    mesh.apply_translation([0, 0, -mesh.bounds[0, 2]])
    pts, face = trimesh.sample.sample_surface_even(mesh, 1024, seed=0)
    cloud = Cloud(np.asarray(pts), mesh.face_normals[face])
    prepared = prepare_hand(load_catalog_hand("allegro-3f"))
    hand = prepared.hand
    # a "network list": 80 of the baseline's sets in reverse, and point scores favouring some points
    net_sets = rank_baseline(hand, cloud, max_candidates=400).sets[:80][::-1].copy()
    scores = np.random.default_rng(0).normal(size=len(cloud.points))
    served = served_first(prepared, cloud, net_sets, scores)
    key = [tuple(sorted(s)) for s in served.tolist()]
    assert len(served) and len(set(key)) == len(key)  # each set once
    assert closure_of(cloud, served)[0].all() and clears_support(hand, cloud.points, cloud.normals, served, TABLE).all()
    fc, q = closure_of(cloud, net_sets)
    net = in_shape_order(hand, cloud, Ranking(net_sets, np.zeros(80), fc, q, 80), drop=True)
    head = net.sets[net.fc]
    head = head[clears_support(hand, cloud.points, cloud.normals, head, TABLE)]
    assert np.array_equal(served[:len(head)], head)  # the network's list first, in the ranker's order
    net_keys = {tuple(sorted(s)) for s in net.sets.tolist()}
    assert not net_keys & set(key[len(head):])  # then the baseline's sets, none of the network's again
