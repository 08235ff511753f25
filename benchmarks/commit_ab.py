"""Paired A/B of two versions of the code through the service's ``predict``: this checkout against an earlier
commit, request by request on the same clouds.

    python benchmarks/commit_ab.py --before 6452700 --methods pssn baseline --timeout-ms 1000 \
        --hands g1-dex3-hand allegro-3f jaco-3f robotiq-3f allegro shadow inspire-hand --name commit_ab

The commit is checked out into a temporary ``git worktree``; each side runs in a worker process of its own tree
(its ``unigrasp`` and ``service``, its ``models/``). A worker prepares each hand once, runs one request untimed
(the compiled kernels and the hand's caches) and then answers one request at a time when asked. The two workers
alternate request by request (which goes first alternating too), so the machine's drift falls on both alike;
each reports its own wall time of ``predict``. Where neither side's budget binds, the grasps should be the same
when the change was meant to keep them: the table's last column says so.

Hands: catalog names or the held-out hands. Writes results/<name>.json, the section "Code A/B" of
docs/RESULTS.md, and its chart (docs/network/<name>.png, benchmarks/plot_ab.py).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from common import ROOT, held_out_clouds, publish_with_chart
from plot_ab import plot
from unreached_ab import ab_row, ab_table

#: The worker: run in a tree's root with that tree first on sys.path; reads one JSON request per line
#: ({"hand", "method"} to prepare, then {"i"} per request), answers one JSON line each.
WORKER = r"""
import json, sys, time
import numpy as np
sys.path.insert(0, ".")
from service.models import load_models
from training.data.hands import load_dataset_hand
from unigrasp.inference.hands import prepare_hand
from unigrasp.inference.predictor import predict, warm_up
clouds = np.load(sys.argv[1])
timeout_s = float(sys.argv[2])
TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)
warm_up()
models = load_models("models")
for line in sys.stdin:
    msg = json.loads(line)
    if "hand" in msg:
        hand = load_dataset_hand(msg["hand"])
        t0 = time.perf_counter()
        prepared = prepare_hand(hand, models.embedder)
        ranker = models.ranker(msg["method"], hand.n_fingers)
        answer = {"prepare_s": time.perf_counter() - t0, "fingers": hand.n_fingers}
        predict(prepared, clouds["p0"], clouds["n0"], ranker, top_k=10, timeout_s=timeout_s, support_plane=TABLE,
                seed=0)  # not timed: compiled kernels and the hand's caches warm
    else:
        i = msg["i"]
        t0 = time.perf_counter()
        res = predict(prepared, clouds[f"p{i}"], clouds[f"n{i}"], ranker, top_k=10, timeout_s=timeout_s,
                      support_plane=TABLE, seed=i)
        answer = {"ms": (time.perf_counter() - t0) * 1e3, "grasps": len(res.grasps),
                  "baseline": sum(g.source == "baseline" for g in res.grasps),
                  "sets": [[int(c) for c in g.indices] for g in res.grasps]}
    print(json.dumps(answer), flush=True)
"""


class Worker:
    """One side's worker process (:data:`WORKER`) in ``tree``."""

    def __init__(self, tree: Path, clouds: Path, timeout_s: float) -> None:
        self.proc = subprocess.Popen([sys.executable, "-c", WORKER, str(clouds), str(timeout_s)], cwd=tree,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)

    def ask(self, msg: dict[str, Any]) -> dict[str, Any]:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(json.dumps(msg) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"the worker in {self.proc.args} ended (exit {self.proc.wait()})")
        answer: dict[str, Any] = json.loads(line)
        return answer

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        self.proc.wait()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, help="the earlier commit (any git revision)")
    ap.add_argument("--hands", nargs="+", required=True)
    ap.add_argument("--objects", type=int, default=6, help="held-out objects (the service benchmark's clouds)")
    ap.add_argument("--rounds", type=int, default=2, help="passes over the clouds (requests = objects x rounds)")
    ap.add_argument("--timeout-ms", type=int, default=1000)
    ap.add_argument("--methods", nargs="+", default=["pssn"], choices=["pssn", "baseline"])
    ap.add_argument("--name", default="commit_ab")
    ap.add_argument("--png", type=Path, help="the chart of each request's pair (default docs/network/<name>.png)")
    args = ap.parse_args()
    rev = subprocess.run(["git", "rev-parse", "--short", args.before], cwd=ROOT, check=True, capture_output=True,
                         text=True).stdout.strip()
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, check=True, capture_output=True,
                          text=True).stdout.strip()
    clouds = held_out_clouds(args.objects) * args.rounds
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        old_tree = Path(tmp) / "before"
        subprocess.run(["git", "worktree", "add", "--detach", str(old_tree), rev], cwd=ROOT, check=True,
                       capture_output=True)
        try:
            npz = Path(tmp) / "clouds.npz"
            np.savez(npz, **{f"{k}{i}": a for i, (_, p, n) in enumerate(clouds) for k, a in (("p", p), ("n", n))})
            workers = {False: Worker(old_tree, npz, args.timeout_ms / 1e3), True: Worker(ROOT, npz,
                                                                                        args.timeout_ms / 1e3)}
            try:
                for name, method in ((h, m) for h in args.hands for m in args.methods):
                    prep = {after: w.ask({"hand": name, "method": method}) for after, w in workers.items()}
                    out: dict[bool, dict[str, list[float]]] = {d: {"ms": [], "grasps": [], "baseline": []}
                                                               for d in (False, True)}
                    same = []
                    for i in range(len(clouds)):
                        answers = {}
                        for after in ((False, True) if i % 2 == 0 else (True, False)):
                            answers[after] = a = workers[after].ask({"i": i})
                            for key in ("ms", "grasps", "baseline"):
                                out[after][key].append(a[key])
                        same.append(answers[False]["sets"] == answers[True]["sets"])
                    row = ab_row(name, method, prep[True]["fingers"], prep[True]["prepare_s"], out, args.timeout_ms)
                    row["prepare_s_before"] = prep[False]["prepare_s"]
                    row["same_grasps"] = float(np.mean(same))
                    rows.append(row)
                    print({k: v for k, v in row.items() if k != "pairs_ms"}, flush=True)
            finally:
                for w in workers.values():
                    w.close()
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(old_tree)], cwd=ROOT, check=True,
                           capture_output=True)
    lines = ab_table(rows, extra=("same grasps", "same_grasps"))
    lines += ["", f"through `predict` (the service's path) with each tree's shipped models, top 10, budget "
              f"{args.timeout_ms} ms, table at z = 0, {args.objects} held-out objects' 8-view clouds x {args.rounds}; "
              f"'before': the code at {rev}, 'after': at {head} (and the working tree's changes, if any), each in a "
              "worker process of its own, the two alternating request by request; 'same grasps': the share of "
              "requests whose grasps (contact points, in order) were the same on both sides."]
    publish_with_chart(args.name, "Code A/B", {"rows": rows, "timeout_ms": args.timeout_ms, "before": rev,
                                              "after": head, "objects": args.objects, "rounds": args.rounds},
                       "\n".join(lines), args.png or Path("docs/network") / f"{args.name}.png", plot)


if __name__ == "__main__":
    main()
