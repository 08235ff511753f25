"""Two settings of the service's network path, paired request by request: the network's list searched hard or
given up where the IK reaches none of it (``--compare unreached``), or the baseline's sets after the network's
list in the baseline's own order or the network's (``--compare network-order``).

With ``method: pssn`` the service checks the network's ranked sets with a quick pass, and the sets it rejects
get the oracle's full search; while grasps are missing the baseline's ranking follows (``AfterNetwork``).
``predict(search_unreached=True)`` runs that full search whatever the quick pass found, ``False`` (the
service's default since session 26) only where the quick pass's IK solved at least one of the network's sets.
Both run here in one process on the same hands, clouds and seeds, the two alternating request by request
(which goes first alternates too), through the service's own ``predict`` with the shipped models, so the
machine's drift cancels out of the ratio::

    python benchmarks/unreached_ab.py --hands inspire-hand fourier-hand psyonic-hand g1-dex3-hand shadow allegro

``predict(network_order=False)`` verifies the baseline's ranking after the network's list in the baseline's order,
``True`` (the default since session 28) with its head in the order of the network's stage-1 point scores
(``AfterNetwork``, from 3 fingers on)::

    python benchmarks/unreached_ab.py --compare network-order --hands inspire-hand fourier-hand psyonic-hand \
        tiago-hand shadow allegro allegro-3f jaco-3f robotiq-3f g1-dex3-hand --name network_order_ab

``--compare near-first``: the full search after the quick pass in rank order, or with the quick pass's near
misses first (``unigrasp.grasp.verify.NEAR_MISS_M``, the default since session 28); every method's requests::

    python benchmarks/unreached_ab.py --compare near-first --methods pssn baseline --hands shadow tiago-hand \
        allegro jaco-3f --name near_first_ab

``--compare pace``: each verification pass measuring its own seconds per set from its first batch, run uncut,
always beginning one more set, and the later rankings run to their end (before session 29), or one pace per
request, shared by its passes, the full search's first batch cut at the quick pass's rate times the ratio of
their IK problems (and a margin), each batch near the deadline to half of what fits, no set begun that would not
end before the deadline (``unigrasp.grasp.verify.Pace``), and the baseline's rankings stopped part way at half
the time left (``unigrasp.grasp.baseline.LATER_SHARE``; the default); at the network's default budget, where the
deadline falls inside the full search::

    python benchmarks/unreached_ab.py --compare pace --methods pssn baseline --timeout-ms 1000 --hands shadow \
        tiago-hand inspire-hand allegro jaco-3f --name pace_ab

``--compare shape-seed``: the baseline's proposals matching the hand's configurations of each request's seed
(before session 29; the benchmark's requests have seeds 0-11) or of one seed, built with the hand
(``unigrasp.grasp.proposals.SERVICE_SHAPE_SEED``, the default)::

    python benchmarks/unreached_ab.py --compare shape-seed --methods pssn baseline --hands g1-dex3-hand allegro-3f \
        jaco-3f allegro --name shape_seed_ab

Hands: catalog names or the held-out hands (``unigrasp.hands.sources.heldout``). Writes results/<name>.json and
the section "Unreached network lists" ("Network order of the baseline's sets", "Full search order") of
docs/RESULTS.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from common import ROOT, held_out_clouds, publish_with_chart
from plot_ab import plot

import unigrasp.grasp.baseline as baseline
import unigrasp.grasp.verify as verify
import unigrasp.inference.predictor as predictor

NEAR_MISS_M = verify.NEAR_MISS_M  # the default, restored by the "after" arm

TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)


def _near_first(after: bool) -> dict[str, Any]:
    """The full search's order: rank order before (NEAR_MISS_M = 0), the quick pass's near misses first after."""
    verify.NEAR_MISS_M = NEAR_MISS_M if after else 0.0
    return {}


class _PerPass(verify.Pace):
    """The verifier before session 29: each pass's rate from its own batches only, and one more set always begun."""

    def sets_before(self, effort: verify.Effort, seconds_left: float) -> int | None:
        per_set = self.per_set.get(effort)
        return None if per_set is None else max(1, int(seconds_left / per_set))


PACE, SHARE_OF_TIME_LEFT, LATER_SHARE = verify.Pace, verify.SHARE_OF_TIME_LEFT, baseline.LATER_SHARE


def _pace(after: bool) -> dict[str, Any]:
    """One pace per request, shared by its passes, batches near the deadline cut to a share of what fits and the
    later rankings stopped part way (after), or a fresh per-pass pace for each verification, batches cut to all
    that fits and the later rankings run to their end (before)."""
    verify.Pace = PACE if after else _PerPass  # type: ignore[misc]
    baseline.Pace = PACE if after else (lambda: None)  # type: ignore[assignment,misc]
    verify.SHARE_OF_TIME_LEFT = SHARE_OF_TIME_LEFT if after else 1.0
    baseline.LATER_SHARE = LATER_SHARE if after else 1e9  # a ranking's stop far past any deadline
    return {}


def _shape_seed(after: bool) -> dict[str, Any]:
    """The service's baseline matching the hand's configurations of one seed, built with the hand (after), or
    those of each request's seed, built for it (before session 29)."""
    predictor.SERVICE_SHAPE_SEED = SERVICE_SHAPE_SEED if after else None  # type: ignore[assignment]
    return {}


SERVICE_SHAPE_SEED = predictor.SERVICE_SHAPE_SEED
#: --compare: the predict keywords (and module settings) of each setting, before and after; the section; what
#: each means.
COMPARE: dict[str, tuple[Callable[[bool], dict[str, Any]], str, str]] = {
    "unreached": (lambda after: {"search_unreached": not after}, "Unreached network lists",
                  "'before': the network's list always gets the full search of what its quick pass rejected "
                  "(`search_unreached=True`); 'after': not where the quick pass's IK solved none of its sets (the "
                  "default)"),
    "network-order": (lambda after: {"network_order": after}, "Network order of the baseline's sets",
                      "'before': the baseline's sets after the network's list in the baseline's order "
                      "(`network_order=False`); 'after': their first 256 in force closure in the order of the "
                      "network's summed stage-1 point scores (the default, from 3 fingers on)"),
    "near-first": (_near_first, "Full search order",
                   "'before': the full search after the quick pass in rank order (`NEAR_MISS_M = 0`); 'after': "
                   "the sets whose quick attempt came within 5 mm of every contact first, each part in rank order "
                   "(the default)"),
    "shape-seed": (_shape_seed, "Shape table per hand",
                   "'before': the baseline's proposals match the hand's configurations drawn with the request's seed, "
                   "built for each new seed; 'after': those of one seed, built when the hand is prepared (the "
                   "default)"),
    "pace": (_pace, "Verification pace",
             "'before': each verification pass paced by its own batches, its first batch uncut, one more set "
             "always begun and the later rankings run to their end (session 28); 'after': one pace per request, "
             "the full search's first batch cut at an estimate from the quick pass's (and its rate floored there), "
             "each batch near the deadline to half of what fits, no set begun that would not end by it, and the "
             "baseline's rankings stopped part way at half the time left (the default)"),
}


def ab_row(name: str, method: str, fingers: int, prepare_s: float, out: dict[bool, dict[str, list[float]]],
           timeout_ms: float) -> dict[str, Any]:
    """One hand and method's row of a paired A/B: ``out[after]`` holds each request's "ms", "grasps" and
    "baseline" (grasps from the baseline) for the two arms, request by request in the same order."""
    before, after = np.array(out[False]["ms"]), np.array(out[True]["ms"])
    return {"hand": name, "method": method, "fingers": fingers, "requests": len(before), "prepare_s": prepare_s,
            **{f"{k}_{w}": v for w, d in (("before", False), ("after", True)) for k, v in (
                ("p50_ms", float(np.median(out[d]["ms"]))), ("p99_ms", float(np.percentile(out[d]["ms"], 99))),
                ("grasps_median", float(np.median(out[d]["grasps"]))),
                ("all10", float(np.mean(np.array(out[d]["grasps"]) >= 10))),
                ("baseline_grasps", float(np.sum(out[d]["baseline"]))),
                ("grasps_total", float(np.sum(out[d]["grasps"]))),
                ("over_max_ms", float(np.max(out[d]["ms"]) - timeout_ms)),
                ("over_100ms", float(np.mean(np.array(out[d]["ms"]) > timeout_ms + 100))))},
            "paired_ratio_median": float(np.median(after / before)),
            "pairs_ms": [[b, a] for b, a in zip(before.tolist(), after.tolist(), strict=True)]}


def ab_table(rows: list[dict[str, Any]], extra: tuple[str, str] | None = None) -> list[str]:
    """The markdown table of :func:`ab_row` rows; ``extra``: one more column, (its header, the key of a share in
    each row, shown as a percentage)."""
    head = ("| hand | method | fingers | requests | before: p50 / p99 ms | after: p50 / p99 ms "
            "| paired after/before, median | grasps median, before / after | all 10, before / after "
            "| grasps from the baseline, before / after | past the budget: most ms, before / after "
            "| more than 100 ms past it, before / after |")
    if extra is not None:
        head += f" {extra[0]} |"
    lines = [head, "|" + " --- |" * (12 + (extra is not None))]
    for r in rows:
        lines.append(f"| {r['hand']} | {r['method']} | {r['fingers']} | {r['requests']} | {r['p50_ms_before']:.0f} / "
                     f"{r['p99_ms_before']:.0f} | {r['p50_ms_after']:.0f} / {r['p99_ms_after']:.0f} | "
                     f"{r['paired_ratio_median']:.2f} | {r['grasps_median_before']:.0f} / "
                     f"{r['grasps_median_after']:.0f} | {100 * r['all10_before']:.0f} / "
                     f"{100 * r['all10_after']:.0f} % | "
                     f"{r['baseline_grasps_before']:.0f} of {r['grasps_total_before']:.0f} / "
                     f"{r['baseline_grasps_after']:.0f} of {r['grasps_total_after']:.0f} | "
                     f"{r['over_max_ms_before']:.0f} / {r['over_max_ms_after']:.0f} | "
                     f"{100 * r['over_100ms_before']:.0f} / {100 * r['over_100ms_after']:.0f} % |"
                     + (f" {100 * r[extra[1]]:.0f} % |" if extra is not None else ""))
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hands", nargs="+", required=True)
    ap.add_argument("--objects", type=int, default=6, help="held-out objects (the service benchmark's clouds)")
    ap.add_argument("--rounds", type=int, default=2, help="passes over the clouds (requests = objects x rounds)")
    ap.add_argument("--timeout-ms", type=int, default=5000)
    ap.add_argument("--compare", choices=sorted(COMPARE), default="unreached")
    ap.add_argument("--methods", nargs="+", default=["pssn"], choices=["pssn", "baseline"])
    ap.add_argument("--name", default="unreached_ab")
    ap.add_argument("--png", type=Path, help="the chart of each request's pair (default docs/network/<name>.png)")
    args = ap.parse_args()
    setting, section, meaning = COMPARE[args.compare]

    sys.path.insert(0, str(ROOT))
    from service.models import load_models
    from training.data.hands import load_dataset_hand
    from unigrasp.inference.hands import prepare_hand
    from unigrasp.inference.predictor import predict, warm_up

    warm_up()
    models = load_models(ROOT / "models")
    clouds = held_out_clouds(args.objects) * args.rounds
    rows: list[dict[str, Any]] = []
    for name, method in ((h, m) for h in args.hands for m in args.methods):
        hand = load_dataset_hand(name)
        t0 = time.perf_counter()
        prepared = prepare_hand(hand, models.embedder)
        prepare_s = time.perf_counter() - t0
        ranker = models.ranker(method, hand.n_fingers)
        out: dict[bool, dict[str, list[float]]] = {d: {"ms": [], "grasps": [], "baseline": []} for d in (False, True)}
        for i, (_, p, n) in enumerate(clouds):
            for after in ((False, True) if i % 2 == 0 else (True, False)):
                t0 = time.perf_counter()
                res = predict(prepared, p, n, ranker, top_k=10, timeout_s=args.timeout_ms / 1e3,
                              support_plane=TABLE, seed=i, **setting(after))
                out[after]["ms"].append((time.perf_counter() - t0) * 1e3)
                out[after]["grasps"].append(len(res.grasps))
                out[after]["baseline"].append(sum(g.source == "baseline" for g in res.grasps))
        row = ab_row(name, method, hand.n_fingers, prepare_s, out, args.timeout_ms)
        rows.append(row)
        print({k: v for k, v in row.items() if k != "pairs_ms"}, flush=True)
    lines = ab_table(rows)
    lines += ["", "through `predict` (the service's path) with the shipped models, top 10, budget "
              f"{args.timeout_ms} ms, table at z = 0, {args.objects} held-out objects' 8-view clouds x {args.rounds}; "
              f"{meaning}; the two alternate request by request in one process."]
    publish_with_chart(args.name, section, {"rows": rows, "timeout_ms": args.timeout_ms, "compare": args.compare,
                                            "objects": args.objects, "rounds": args.rounds}, "\n".join(lines),
                       args.png or Path("docs/network") / f"{args.name}.png", plot)


if __name__ == "__main__":
    main()
