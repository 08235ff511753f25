"""benchmarks/fit_order.py: its orders of a ranked list and its bucket tallies, on hand-made distances."""

from __future__ import annotations

import numpy as np

from benchmarks.fit_order import bucket_rates, orders


def test_orders_of_a_list_by_fit_and_rank() -> None:
    d = np.array([0.9, np.inf, 0.1, 0.5, np.inf, 0.2])
    o = orders(d)
    assert o["ranked"].tolist() == [0, 1, 2, 3, 4, 5]
    assert o["fit_first"].tolist() == [0, 2, 3, 5, 1, 4]  # fits in rank order, then the misfits
    assert o["distance"].tolist() == [2, 5, 3, 0]
    # rank fraction + distance: 0 -> 0.9, 2 -> 0.433, 3 -> 1.0, 5 -> 1.033
    assert o["rank_distance"].tolist() == [2, 0, 3, 5]


def test_bucket_rates_count_and_share() -> None:
    values = np.array([0.1, 0.2, 0.3, 0.8, 0.9])
    valid = np.array([True, False, True, False, False])
    b = bucket_rates(values, valid, (0.0, 0.25, 0.5, 0.75, 1.0))
    assert [x["sets"] for x in b] == [2, 1, 0, 2]
    assert [x["valid"] for x in b] == [0.5, 1.0, None, 0.0]
