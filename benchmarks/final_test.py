"""The shipped networks against the baseline on a test build that chose nothing, each figure with its interval.

Reads the results/*.json that benchmarks/accuracy.py wrote for the shipped models on one dataset (one file per
finger count, or one with both) and writes, per hand, the last stage's Top1 and Top10 of the network, of the
network's list in the service's order (for 3 fingers: the hand's shape order, the +shape rows), of the
baseline, of the baseline in shape order and of the baseline in the network's order (from 3 fingers: the
B+net+shape or B+net rows, where the file has them; what the service verifies after the network's list), each
Top1 with its 95 % Wilson interval, and the served order's Top1 less the baseline's; a table in docs/RESULTS.md
and a bar chart (``--png``)::

    python benchmarks/final_test.py --section "Final test" --name final_test --png docs/network/final_test.png \\
        results/accuracy_s22_final_2f.json results/accuracy_s22_final_3f.json \\
        --chosen results/accuracy_s22_shipped2_cpu.json --chosen results/accuracy_s21_B.json

``--chosen`` adds, per hand, the served Top1 measured on the build the model was chosen on (the same model),
so that the two builds' figures stand side by side: how far the choosing build's figure leaned.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.candidates import wilson
from benchmarks.common import from_root, publish_with_chart
from benchmarks.compose_accuracy import compose


def last_stage(rows: dict[str, dict], key: str) -> dict[str, float | int] | None:
    """cases, top1, top10 of the last stage of one row ("2|test|T panda-hand"), None when absent."""
    row = rows.get(key)
    if row is None:
        return None
    last = int(key.split("|", 1)[0])
    rates = row["rates"]
    return {"cases": int(row["cases"]), "top1": float(rates[f"s{last}_top1"]),
            "top10": float(rates[f"s{last}_top10"])}


def collect(files: list[Path], chosen: list[Path]) -> dict[str, object]:
    merged = compose(files)
    rows: dict[str, dict] = merged["rows"]
    datasets = {r["dataset"] for r in merged["runs"]}
    before: dict[str, dict] = {}
    for f in chosen:
        d = json.loads(f.read_text())
        before.update({k: dict(v, dataset=d["runs"][-1]["dataset"]) for k, v in d["rows"].items()})
    hands = []
    for key in rows:
        n, split, name = key.split("|", 2)
        kind, _, hand = name.partition(" ")
        if split != "test" or kind not in ("T", "U"):
            continue
        net = last_stage(rows, key)
        assert net is not None
        served_key = f"{n}|test|{kind}+shape {hand}"
        served = last_stage(rows, served_key) or net
        base = last_stage(rows, f"{n}|test|B {hand}")
        base_shape = last_stage(rows, f"{n}|test|B+shape {hand}")
        base_net = last_stage(rows, f"{n}|test|B+net+shape {hand}") or last_stage(rows, f"{n}|test|B+net {hand}")
        entry: dict[str, object] = {"hand": hand, "kind": kind, "fingers": int(n), "cases": net["cases"],
                                    "network": net, "served": served, "served_is_shape": served is not net,
                                    "baseline": base, "baseline_shape": base_shape, "baseline_network_order": base_net}
        for r in (net, served, base, base_shape, base_net):
            if r is not None:
                if r["cases"] != net["cases"]:
                    raise ValueError(f"{hand}: rows on different cases ({r['cases']} against {net['cases']})")
                r["top1_ci"] = wilson(float(r["top1"]), int(r["cases"]))
        if base is not None:
            entry["served_minus_baseline"] = float(served["top1"]) - float(base["top1"])
        picked = last_stage(before, served_key) or last_stage(before, key)
        if picked is not None:
            picked["dataset"] = before[served_key if served_key in before else key]["dataset"]
            entry["chosen_on"] = picked
        hands.append(entry)
    hands.sort(key=lambda e: (e["fingers"], e["kind"], e["hand"]))
    return {"datasets": sorted(datasets), "hands": hands}


def _cell(r: dict | None) -> str:
    if r is None:
        return "-"
    lo, hi = r["top1_ci"]
    return f"{100 * r['top1']:.1f} [{100 * lo:.0f}-{100 * hi:.0f}] / {100 * r['top10']:.1f}"


def markdown(result: dict[str, object]) -> str:
    hands: list[dict] = result["hands"]  # type: ignore[assignment]
    chosen = any("chosen_on" in e for e in hands)
    head = ["hand", "cases", "network", "served order", "baseline", "baseline, shape order",
            "baseline, network order", "served - baseline, Top1"]
    head += ["served Top1 where chosen (cases)"] if chosen else []
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for e in hands:
        served = e["served"] if e["served_is_shape"] else None
        diff = e.get("served_minus_baseline")
        cells = [f"{e['kind']} {e['hand']}", str(e["cases"]), _cell(e["network"]),
                 _cell(served) if served else "as network", _cell(e["baseline"]), _cell(e["baseline_shape"]),
                 _cell(e.get("baseline_network_order")), "-" if diff is None else f"{100 * diff:+.1f}"]
        if chosen:
            c = e.get("chosen_on")
            cells.append("-" if c is None else f"{100 * c['top1']:.1f} ({c['cases']})")
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Last stage Top1 [its 95 % Wilson interval] / Top10, % of the cases; every row on "
              + ", ".join(f"`{d}`" for d in result["datasets"]) + " (test split). 'served order': the network's "
              "list in the order the service checks it (3 fingers: the sets the hand's fingertips can take first, "
              "`unigrasp.grasp.reach.shape_order`; 2 fingers: the network's own order). 'baseline, network order': "
              "the baseline's first 256 sets in force closure by the network's summed stage-1 point scores (3 "
              "fingers: then in shape order), as the service verifies them after the network's list; '-' where "
              "the file has no such row. The intervals are per figure: two rows on the same cases are correlated."]
    return "\n".join(lines)


def plot(result: dict[str, object], path: Path) -> None:
    import numpy as np

    from unigrasp.viz import pyplot, save_figure

    plt = pyplot()

    hands: list[dict] = result["hands"]  # type: ignore[assignment]
    series = [("served", "network, served order"), ("baseline", "baseline")]
    if any(e.get("baseline_network_order") for e in hands):
        series.append(("baseline_network_order", "baseline, network order"))
    fig, ax = plt.subplots(figsize=(max(7, 0.8 * len(hands)), 4.5))
    x = np.arange(len(hands))
    width = 0.8 / len(series)
    for i, (key, label) in enumerate(series):
        vals = [e.get(key) for e in hands]
        top1 = np.array([100 * v["top1"] if v else 0.0 for v in vals])
        lo = np.array([100 * v["top1_ci"][0] if v else 0.0 for v in vals])
        hi = np.array([100 * v["top1_ci"][1] if v else 0.0 for v in vals])
        ax.bar(x + (i - (len(series) - 1) / 2) * width, top1, width, yerr=[top1 - lo, hi - top1], capsize=2,
               label=label, color=plt.get_cmap("tab10")(i))
    ax.set_xticks(x, [f"{e['kind']} {e['hand']} ({e['cases']})" for e in hands], fontsize=7, rotation=30,
                  ha="right")
    ax.set_ylabel("last stage Top1 (%), 95 % interval")
    ax.set_ylim(0, 100)
    ax.legend(fontsize=8)
    ax.set_title(", ".join(result["datasets"]) + ": the network in the served order and the baseline, test split",  # type: ignore[arg-type]
                 fontsize=9)
    save_figure(fig, path, dpi=100)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("files", nargs="+", type=Path, help="results/accuracy_<name>.json of the shipped models")
    ap.add_argument("--chosen", action="append", type=Path, default=[],
                    help="results/accuracy_<name>.json of the same models on the build they were chosen on")
    ap.add_argument("--name", required=True, help="results/<name>.json")
    ap.add_argument("--section", required=True, help="the docs/RESULTS.md section it writes")
    ap.add_argument("--png", type=Path, default=None)
    args = ap.parse_args()
    result = collect([from_root(f) for f in args.files], [from_root(f) for f in args.chosen])
    publish_with_chart(args.name, args.section, result, markdown(result), args.png, plot)


if __name__ == "__main__":
    main()
