"""The training runs behind the shipped models, from their run folders: the autoencoder's Chamfer (train and
held-out grippers, beside the paper's), and per PSSN stage its steps, samples and losses at the start and
the end of the run (means over 100 steps of the recorded history).

    python benchmarks/training.py [--runs runs] -> results/training.json and a section of docs/RESULTS.md
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import write_json, write_section

PAPER_CHAMFER = {"train": 4.9e-5, "held_out": 4.4e-5}
WINDOW = 100


def _window(history: dict[str, list[tuple[int, float]]], key: str, last: bool) -> float | None:
    pts = history.get(key) or []
    if not pts:
        return None
    vals = [v for _, v in (pts[-WINDOW:] if last else pts[:WINDOW])]
    return float(np.mean(vals))


def collect(runs: Path) -> dict[str, Any]:
    from training.loop import load_checkpoint

    out: dict[str, Any] = {"autoencoder": None, "pssn": []}
    ae = runs / "autoencoder"
    if (ae / "metrics.json").is_file():
        m = json.loads((ae / "metrics.json").read_text())
        ck = load_checkpoint(ae / "last.pt", "autoencoder")
        out["autoencoder"] = {k: m[k] for k in ("step", "train_chamfer", "held_out_chamfer", "train_clouds",
                                                "held_out_clouds", "parameters")} | {
            "grippers": ck.config["grippers"], "configurations": ck.config["configurations"]}
    for stage_dir in sorted(runs.glob("pssn-*/stage*")):
        if not (stage_dir / "metrics.json").is_file():
            continue
        m = json.loads((stage_dir / "metrics.json").read_text())
        ck = load_checkpoint(stage_dir / "last.pt", "pssn")
        h = ck.history
        out["pssn"].append({"run": stage_dir.parent.name, "stage": m["stage"], "steps": m["step"],
                            "samples": m["samples"], "rank_first": _window(h, "rank", False),
                            "rank_last": _window(h, "rank", True), "normal_last": _window(h, "normal", True),
                            "parameters": m["parameters"]})
    return out


def table(c: dict[str, Any]) -> str:
    lines = []
    a = c["autoencoder"]
    if a:
        lines += [f"Gripper autoencoder: {a['grippers']} procedural grippers x {a['configurations']} configurations "
                  f"({a['train_clouds']} training, {a['held_out_clouds']} held-out clouds of held-out grippers), "
                  f"{a['step']} steps, {a['parameters']:,} parameters.", "",
                  "| Chamfer | train | held-out grippers |", "| --- | --- | --- |",
                  f"| ours | {a['train_chamfer']:.2e} | {a['held_out_chamfer']:.2e} |",
                  f"| paper | {PAPER_CHAMFER['train']:.1e} | {PAPER_CHAMFER['held_out']:.1e} |", ""]
    if c["pssn"]:
        lines += ["PSSN, stage by stage (earlier stages frozen); ListNet loss over the stage's list, mean of the "
                  f"first and the last {WINDOW} steps; normal loss = -mean cosine to the true normals:", "",
                  "| run | stage | steps | samples | ListNet first | ListNet last | normal last |",
                  "| --- | --- | --- | --- | --- | --- | --- |"]
        for r in c["pssn"]:
            nl = "" if r["normal_last"] is None else f"{r['normal_last']:.3f}"
            lines.append(f"| {r['run']} | {r['stage']} | {r['steps']} | {r['samples']} | {r['rank_first']:.3f} | "
                         f"{r['rank_last']:.3f} | {nl} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=Path, default=Path("runs"))
    args = ap.parse_args()
    c = collect(args.runs)
    write_json("training", c)
    print(table(c))
    write_section("Training (the shipped models)", "python benchmarks/training.py " + " ".join(sys.argv[1:]),
                  table(c))


if __name__ == "__main__":
    main()
