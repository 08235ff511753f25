"""Several networks' accuracy runs on the same test cases side by side, with each figure's 95 % interval.

Reads results/*.json written by benchmarks/accuracy.py (one run per network, the same dataset and cases) and
writes, per hand, the last stage's Top1 and Top10 of every run with a Wilson interval, the swap test's Top1,
a table in docs/RESULTS.md and a bar chart (``--png``)::

    python benchmarks/candidates.py --section "Candidates, session 19" --name candidates_s19 \\
        --png docs/network/candidates_s19.png shipped=results/accuracy_s18_big_shipped.json \\
        "averaged s0=results/accuracy_s19_big_avg_s0.json"

The intervals are per figure, not for a difference: two runs on the same cases are correlated, so two
overlapping intervals do not show that the runs are equal, and the table says nothing about per-case pairs.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import from_root, publish_with_chart

Z95 = 1.959964


def wilson(p: float, n: int) -> tuple[float, float]:
    """The 95 % Wilson interval of a share p of n cases."""
    if n == 0:
        return (0.0, 1.0)
    d = 1 + Z95**2 / n
    mid = (p + Z95**2 / (2 * n)) / d
    half = Z95 * math.sqrt(p * (1 - p) / n + Z95**2 / (4 * n * n)) / d
    return (max(0.0, mid - half), min(1.0, mid + half))


def read_run(path: Path) -> dict[str, dict[str, float | int]]:
    """hand row ("T allegro-3f", "U shadow-3f", "swap a/b") -> cases, top1, top10 of the last stage."""
    rows = json.loads(path.read_text())["rows"]
    out: dict[str, dict[str, float | int]] = {}
    for key, row in rows.items():
        n, _, name = key.split("|", 2)
        last = int(n)
        kind = name.split(" ", 1)[0]
        if kind not in ("T", "U", "swap") or "+" in name:
            continue
        rates = row["rates"]
        out[name] = {"cases": int(row["cases"]), "top1": float(rates[f"s{last}_top1"]),
                     "top10": float(rates.get(f"s{last}_top10", math.nan))}
    return out


def compare(runs: list[tuple[str, Path]]) -> dict[str, object]:
    table = {label: read_run(path) for label, path in runs}
    hands = [h for h in table[runs[0][0]] if not h.startswith("swap")]
    for label, rows in table.items():
        for hand in hands:
            if hand not in rows:
                raise ValueError(f"{label}: no row {hand!r}")
            if rows[hand]["cases"] != table[runs[0][0]][hand]["cases"]:
                raise ValueError(f"{label}: {hand} has {rows[hand]['cases']} cases, {runs[0][0]} "
                                 f"{table[runs[0][0]][hand]['cases']}: not the same test")
    out = []
    for label, path in runs:
        rows = table[label]
        entry: dict[str, object] = {"run": label, "file": str(path)}
        for hand in hands:
            r = rows[hand]
            entry[hand] = {**r, "top1_ci": wilson(float(r["top1"]), int(r["cases"]))}
        entry["swap"] = {h: rows[h]["top1"] for h in rows if h.startswith("swap")}
        out.append(entry)
    return {"hands": hands, "runs": out}


def markdown(result: dict[str, object]) -> str:
    hands: list[str] = result["hands"]  # type: ignore[assignment]
    runs: list[dict] = result["runs"]  # type: ignore[assignment]
    first = runs[0]
    head = "| run | " + " | ".join(f"{h} ({first[h]['cases']})" for h in hands) + " | swap Top1 |"
    lines = [head, "| --- |" + " --- |" * (len(hands) + 1)]
    for r in runs:
        cells = []
        for h in hands:
            c = r[h]
            lo, hi = c["top1_ci"]
            cells.append(f"{100 * c['top1']:.1f} [{100 * lo:.0f}-{100 * hi:.0f}] / {100 * c['top10']:.1f}")
        swap = " / ".join(f"{100 * v:.1f}" for v in r["swap"].values()) or "-"
        lines.append(f"| {r['run']} | " + " | ".join(cells) + f" | {swap} |")
    names = " / ".join(k.removeprefix("swap ") for k in first["swap"]) if first["swap"] else ""
    lines += ["", "Last stage Top1 [its 95 % Wilson interval] / Top10, % of the cases in the header"
              + (f"; swap: Top1 of the second hand's cases ranked with the first's feature ({names})" if names
                 else "") + "."]
    return "\n".join(lines)


def plot(result: dict[str, object], path: Path) -> None:
    import numpy as np

    from unigrasp.viz import pyplot, save_figure

    plt = pyplot()

    hands: list[str] = result["hands"]  # type: ignore[assignment]
    runs: list[dict] = result["runs"]  # type: ignore[assignment]
    width = 0.8 / len(runs)
    fig, ax = plt.subplots(figsize=(min(18, max(7, 0.35 * len(hands) * len(runs))), 4.5))
    x = np.arange(len(hands))
    for i, r in enumerate(runs):
        top1 = np.array([100 * r[h]["top1"] for h in hands])
        lo = np.array([100 * r[h]["top1_ci"][0] for h in hands])
        hi = np.array([100 * r[h]["top1_ci"][1] for h in hands])
        ax.bar(x + (i - (len(runs) - 1) / 2) * width, top1, width, yerr=[top1 - lo, hi - top1], capsize=2,
               label=r["run"], color=plt.get_cmap("tab20")(i % 20))
    ax.set_xticks(x, hands)
    ax.set_ylabel("last stage Top1 (%), 95 % interval")
    ax.set_ylim(0, 100)
    ax.legend(fontsize=7, ncol=2)
    save_figure(fig, path, dpi=100)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", help="LABEL=results/accuracy_<name>.json, the first the reference")
    ap.add_argument("--name", required=True, help="results/<name>.json")
    ap.add_argument("--section", required=True, help="the docs/RESULTS.md section it writes")
    ap.add_argument("--png", type=Path, default=None)
    args = ap.parse_args()
    runs = []
    for spec in args.runs:
        label, sep, file = spec.partition("=")
        if not sep:
            ap.error(f"{spec!r}: write LABEL=FILE")
        runs.append((label, from_root(Path(file))))
    result = compare(runs)
    publish_with_chart(args.name, args.section, result, markdown(result), args.png, plot)


if __name__ == "__main__":
    main()
