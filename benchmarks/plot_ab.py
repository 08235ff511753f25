"""Picture of a paired A/B run of benchmarks/unreached_ab.py (its results/<name>.json): each request's time,
before and after, per hand and method, against the budget. unreached_ab.py draws it itself
(docs/network/<name>.png); for an earlier result:

    python benchmarks/plot_ab.py results/pace_ab.json docs/network/pace_ab.png

One panel per hand and method: every request a line from its "before" time to its "after" time (the pair
ran back to back on the same cloud), the budget a dashed line. Needs matplotlib (the ``viz`` or ``train`` extra).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any


def plot(result: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = result["rows"]
    cols = min(5, len(rows))
    nrows = (len(rows) + cols - 1) // cols
    fig, axes = plt.subplots(nrows, cols, figsize=(2.6 * cols, 2.8 * nrows), squeeze=False, sharey=False)
    budget = float(result["timeout_ms"])
    for ax, row in zip(axes.flat, rows, strict=False):
        for before, after in row["pairs_ms"]:
            late = max(before, after) > budget + 100
            ax.plot([0, 1], [before, after], color="tab:red" if late else "tab:blue", alpha=0.6, marker="o", ms=3)
        ax.axhline(budget, color="black", ls="--", lw=1)
        ax.set_xticks([0, 1], ["before", "after"])
        ax.set_xlim(-0.3, 1.3)
        ax.set_title(f"{row['hand']} {row['method']}", fontsize=9)
        ax.tick_params(labelsize=8)
    for ax in list(axes.flat)[len(rows):]:
        ax.set_visible(False)
    for ax in axes[:, 0]:
        ax.set_ylabel("request ms", fontsize=9)
    fig.suptitle(f"{result.get('benchmark', path.stem)}: each request before -> after (red: more than 100 ms past the "
                 f"{budget:.0f} ms budget, dashed)", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("result", type=Path, help="results/<name>.json of benchmarks/unreached_ab.py")
    ap.add_argument("png", type=Path)
    args = ap.parse_args()
    plot(json.loads(args.result.read_text()), args.png)
    print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
