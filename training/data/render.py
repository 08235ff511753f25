"""PNGs of object clouds with their stored valid contact sets (``unigrasp dataset render``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from training.data.shards import read_shard

#: Valid sets drawn per panel.
SETS_PER_PANEL = 8


def render_samples(root: Path, n: int, out: Path | None = None, seed: int = 0) -> list[Path]:
    """One PNG per sampled pair shard: a panel per hand, the cloud in grey and up to 8 valid sets
    (contacts as coloured dots joined by a line). Returns the files written (under ``root/render`` by default)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    root = Path(root)
    out = Path(out) if out is not None else root / "render"
    shards = sorted((root / "pairs").rglob("*.h5"))
    if not shards:
        raise FileNotFoundError(f"no pair shards under {root / 'pairs'}")
    rng = np.random.default_rng(seed)
    written = []
    for path in (shards[i] for i in np.sort(rng.choice(len(shards), min(n, len(shards)), replace=False))):
        pair = read_shard(path)
        if "skipped" in pair:
            continue
        inst = read_shard(root / "instances" / pair["split"] / f"{pair['instance_id']}.h5")
        P = inst["points"]
        hands = list(pair["hands"])
        fig = plt.figure(figsize=(4 * len(hands), 4))
        for j, name in enumerate(hands):
            ax = fig.add_subplot(1, len(hands), j + 1, projection="3d")
            ax.scatter(*P.T, s=1, c="0.7", depthshade=False)
            sets = pair[name]["valid"]["sets"][:SETS_PER_PANEL]
            for i, s in enumerate(sets):
                c = plt.get_cmap("tab10")(i % 10)
                q = P[np.r_[s, s[:1]]] if len(s) > 2 else P[s]
                ax.plot(*q.T, color=c, linewidth=1.2)
                ax.scatter(*P[s].T, s=25, color=c, depthshade=False)
            lo, hi = P.min(0), P.max(0)
            r = float((hi - lo).max()) / 2
            mid = (lo + hi) / 2
            ax.set_xlim(mid[0] - r, mid[0] + r)
            ax.set_ylim(mid[1] - r, mid[1] + r)
            ax.set_zlim(lo[2], lo[2] + 2 * r)
            ax.set_box_aspect((1, 1, 1))
            h = pair[name]
            ax.set_title(f"{name}: {h['n_valid_checked']}/{h['n_checked']} valid, {len(sets)} drawn", fontsize=8)
            ax.tick_params(labelsize=5)
        fig.suptitle(f"{pair['instance_id']} ({pair['split']})", fontsize=9)
        fig.tight_layout()
        target = out / f"{pair['instance_id']}__{path.stem}.png"
        target.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(target, dpi=70)
        plt.close(fig)
        written.append(target)
    return written
