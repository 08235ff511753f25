"""The dataset card: counts, positives per hand and stage, time, relaxation rate, label agreement, size.

Reads shard attributes and array shapes only (cheap), plus the small audit arrays.
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from training.data.build import MANIFEST
from training.data.shards import _h5py

_COUNTS = ("n_candidates", "n_filter_pass", "n_checked", "n_valid_checked", "n_stored", "n_relaxed",
           "n_relaxed_positive", "n_proposals", "n_checked_proposals", "n_valid_checked_proposals")


def _hand_kind(name: str, k: int) -> str:
    return f"procedural {k}-finger" if name.startswith("proc") else name


def collect(root: Path) -> dict[str, Any]:
    """Everything the card shows, as plain numbers (also written as card.json)."""
    h5py = _h5py()
    root = Path(root)
    inst: dict[str, Any] = defaultdict(float)
    per: dict[tuple[str, str], dict[str, Any]] = {}
    agree = {"pos": [0, 0], "neg": [0, 0]}  # stratum -> [agreeing, audited]
    for p in sorted((root / "instances").rglob("*.h5")):
        with h5py.File(p, "r") as f:
            inst[f"{f.attrs['split']}_instances"] += 1
            if "skipped" in f.attrs:
                inst["skipped"] += 1
                continue
            inst["seconds"] += float(f.attrs["seconds"])
            inst["fc_pairs"] += f["fc/k2/sets"].shape[0]
            inst["fc_triplets"] += f["fc/k3/sets"].shape[0]
    for p in sorted((root / "pairs").rglob("*.h5")):
        with h5py.File(p, "r") as f:
            split = str(f.attrs["split"])
            for name in (h for h in f if isinstance(f[h], h5py.Group)):
                g = f[name]
                k = int(g.attrs["k"])
                row = per.setdefault((split, _hand_kind(name, k)), {
                    "split": split, "hand": _hand_kind(name, k), "k": k, "hands": set(), "pairs": 0, "seconds": 0.0,
                    "stage1": 0, "stage2": 0, "stage3": 0, "positives": 0, "audit": 0, "audit_agree": 0,
                    **{c: 0 for c in _COUNTS}})
                row["hands"].add(name)
                row["pairs"] += 1
                row["seconds"] += float(g.attrs["seconds"])
                for c in _COUNTS:
                    row[c] += int(g.attrs.get(c, 0))
                label = g["label"][()]
                row["positives"] += int(label.sum())
                row["stage1"] += int(g["stage1_points"][()].sum())
                row["stage2"] += g["stage2_pairs"].shape[0]
                row["stage3"] += g["stage3_triplets"].shape[0] if "stage3_triplets" in g else 0
                rows, oracle = g["audit/rows"][()], g["audit/oracle"][()].astype(bool)
                if len(rows):
                    relaxed = label[rows].astype(bool)
                    row["audit"] += len(rows)
                    row["audit_agree"] += int((relaxed == oracle).sum())
                    for s, m in (("pos", relaxed), ("neg", ~relaxed)):
                        agree[s][0] += int((relaxed[m] == oracle[m]).sum())
                        agree[s][1] += int(m.sum())
    manifest = json.loads((root / MANIFEST).read_text()) if (root / MANIFEST).is_file() else {"runs": []}
    size = sum(p.stat().st_size for p in root.rglob("*.h5"))
    hands = [{**r, "hands": len(r["hands"])} for r in per.values()]
    tot = {c: sum(r[c] for r in hands) for c in (*_COUNTS, "positives", "audit", "audit_agree", "pairs", "seconds")}
    wall = sum(r["wall_s"] for r in manifest["runs"])
    return {
        "config": manifest.get("config", {}), "runs": manifest["runs"], "wall_s": wall,
        "cpu_s": inst["seconds"] + tot["seconds"], "instances": dict(inst), "hands": hands, "totals": tot,
        "size_bytes": size, "files": sum(1 for _ in root.rglob("*.h5")),
        "sets_checked_per_s": (tot["n_checked"] + tot["audit"]) / wall if wall else float("nan"),
        "sets_labelled_per_s": tot["n_candidates"] / wall if wall else float("nan"),
        "relaxation_share_of_labels": tot["n_relaxed"] / max(tot["n_candidates"], 1),
        "relaxation_share_of_positives": tot["n_relaxed_positive"] / max(tot["positives"], 1),
        "agreement": tot["audit_agree"] / max(tot["audit"], 1),
        "agreement_relaxed_positive": agree["pos"][0] / max(agree["pos"][1], 1),
        "agreement_relaxed_negative": agree["neg"][0] / max(agree["neg"][1], 1),
        "audited": {"relaxed_positive": agree["pos"][1], "relaxed_negative": agree["neg"][1]},
    }


def _pct(a: float, b: float) -> str:
    return f"{100 * a / b:.1f} %" if b else "-"


def _mean(r: dict[str, Any], key: str) -> str:
    return f"{r[key] / max(r['pairs'], 1):.1f}"


def _table(header: list[str], rows: list[list[Any]], right_from: int = 1) -> str:
    align = ["---" if i < right_from else "---:" for i in range(len(header))]
    return "\n".join("| " + " | ".join(map(str, r)) + " |" for r in [header, align, *rows])


#: The agreement with the oracle a label source needs before training may use it (the dataset's target).
AGREEMENT_TARGET = 0.95


def _label_sources(c: dict[str, Any]) -> str:
    """Which label sources training should use, from the measured agreement."""
    if c["agreement"] >= AGREEMENT_TARGET:
        return (f"The relaxation agrees with the oracle on at least {100 * AGREEMENT_TARGET:.0f} % of audited sets: "
                "both label sources are usable.")
    return (f"**Label sources kept for training: the oracle's only.** The relaxation agrees with it on "
            f"{100 * c['agreement']:.1f} % of audited sets, under the {100 * AGREEMENT_TARGET:.0f} % target, so the "
            "shipped training configs read verified labels only (`verified_only: true`, training/config.py).")


def card_markdown(c: dict[str, Any]) -> str:
    """The card as markdown."""
    cfg, t, i = c["config"], c["totals"], c["instances"]
    name = cfg.get("name", "?")
    size = [
        ["object instances (train / test)", f"{i.get('train_instances', 0):.0f} / {i.get('test_instances', 0):.0f} "
                                            f"({i.get('skipped', 0):.0f} skipped as defective)"],
        ["scales (indices into OBJECT_SCALES_M)", cfg.get("scales")],
        ["force-closure candidate sets (pairs / triplets)",
         f"{i.get('fc_pairs', 0):.0f} / {i.get('fc_triplets', 0):.0f}"],
        ["(instance, hand) pairs", t["pairs"]],
        ["candidate sets labelled", t["n_candidates"]],
        ["sets checked by the oracle (labels + audit)", f"{t['n_checked']} + {t['audit']}"],
        ["valid sets found by the oracle / stored with IK solutions", f"{t['n_valid_checked']} / {t['n_stored']}"],
        ["positive labels (oracle + relaxation)",
         f"{t['positives']} ({t['n_valid_checked']} + {t['n_relaxed_positive']})"],
        ["wall time (sum of runs)", f"{c['wall_s']:.0f} s ({c['wall_s'] / 60:.1f} min)"],
        ["CPU time in units", f"{c['cpu_s']:.0f} s"],
        ["oracle throughput", f"{c['sets_checked_per_s']:.1f} sets checked / s (wall)"],
        ["labelling throughput", f"{c['sets_labelled_per_s']:.0f} candidate sets labelled / s (wall)"],
        ["size on disk", f"{c['size_bytes'] / 2**20:.1f} MiB in {c['files']} HDF5 files"],
    ]
    relax = [
        ["labels decided by the relaxation",
         f"{t['n_relaxed']} of {t['n_candidates']} ({100 * c['relaxation_share_of_labels']:.1f} %)"],
        ["positive labels decided by the relaxation",
         f"{t['n_relaxed_positive']} of {t['positives']} ({100 * c['relaxation_share_of_positives']:.1f} %)"],
        ["agreement with the oracle, all audited sets", f"{100 * c['agreement']:.1f} % of {t['audit']}"],
        ["relaxation positive: oracle says valid (precision)",
         f"{100 * c['agreement_relaxed_positive']:.1f} % of {c['audited']['relaxed_positive']}"],
        ["relaxation negative: oracle says invalid",
         f"{100 * c['agreement_relaxed_negative']:.1f} % of {c['audited']['relaxed_negative']}"],
    ]
    hands = [
        [r["split"], r["hand"], r["hands"], r["k"], r["pairs"], r["n_candidates"],
         _pct(r["n_filter_pass"], r["n_candidates"]), r["n_checked"], _pct(r["n_valid_checked"], r["n_checked"]),
         r["n_proposals"], r["n_checked_proposals"],
         _pct(r["n_valid_checked_proposals"], r["n_checked_proposals"]),
         _pct(r["n_valid_checked"] - r["n_valid_checked_proposals"], r["n_checked"] - r["n_checked_proposals"]),
         r["n_stored"], r["positives"], r["n_relaxed_positive"], _mean(r, "stage1"), _mean(r, "stage2"),
         _mean(r, "stage3") if r["k"] == 3 else "-", f"{r['pairs'] and r['seconds'] / r['pairs']:.2f}"]
        for r in sorted(c["hands"], key=lambda r: (r["split"], r["hand"].startswith("procedural"), r["hand"]))]
    runs = [[r["finished"], f"{r['wall_s']:.0f}", r["workers"], r["computed"], r["done_before"], r["failed"],
             "yes" if r["stopped_early"] else "no"] for r in c["runs"]]
    return f"""# Dataset card: `{name}`

Generated by `unigrasp dataset build --config {name}`; this card by
`unigrasp dataset card {cfg.get('out', 'DIR')}`. Labels come from the validity oracle
(`unigrasp.grasp.oracle.validate`: force closure AND IK AND collision free, table at z = 0); see
docs/design-notes.md ("Grasp analysis") and `training/data/shards.py` for the schema.

## Size and time

{_table(["what", "value"], size, 2)}

## The 5 mm relaxation and label agreement

Per (instance, hand) the oracle checks a sample of `checks_per_pair` = {cfg.get('checks_per_pair')} of the
force-closure sets that pass the tip-distance and table-clearance filters (`unigrasp.grasp.clearance`);
every other passing set is labelled by the relaxation (positive iff a stored valid set lies within 5 mm
of it point by point). The audit re-checks
`audit_per_pair` = {cfg.get('audit_per_pair')} relaxation-labelled sets per pair with the oracle (half drawn
among the relaxation's positives, so the strata are reported separately; audited sets keep their
relaxation label).

{_table(["what", "value"], relax, 2)}

Relaxation negatives are the weak labels (a set far from every *stored* valid set may still be valid);
`<hand>/source` in each shard tells oracle labels (1) from relaxation labels (2), and `<hand>/verified`
is 0 for every label the oracle did not check (schema 2): a relaxation positive has no pose or joints
of its own (`<hand>/relaxed_positive/witness` names the stored valid set within 5 mm that labelled it),
so training can weight or drop them (`load_sample(..., verified_only=True)`). {_label_sources(c)}

## Positives per hand and stage

Stage 1: points in some positive set; stage 2: pairs (first, second contact) contained in a positive
set; stage 3: positive triplets; all means per (instance, hand). Procedural grippers are pooled by
finger count. Candidates are the instance's heuristic force-closure sets plus the hand's own sets
(`proposals`: its shape proposals and, from labels revision 4, for 3 to 5 fingers its closing sweeps,
in force closure and not among the heuristic sets; up to `proposal_check_share` =
{cfg.get('proposal_check_share')} of the oracle's checks go to them); the valid rates of the checked sets
are given per source.

{_table(["split", "hand", "hands", "k", "pairs", "candidates", "pass filter", "checked", "valid (checked)",
         "proposals", "checked proposals", "valid (proposals)", "valid (heuristic)", "stored", "positives",
         "of which relaxed", "stage 1", "stage 2", "stage 3", "s / pair"], hands, 2)}

## Runs

{_table(["finished (UTC)", "wall s", "workers", "units computed", "already done", "failed", "stopped early"],
        runs, 1)}
"""


def throughput_table(c: dict[str, Any]) -> str:
    """The one-row table of docs/RESULTS.md: how fast this machine built the dataset."""
    cfg, t = c["config"], c["totals"]
    row = [cfg.get("name", "?"), c["runs"][-1]["workers"] if c["runs"] else "-", t["pairs"], t["n_candidates"],
           t["n_checked"] + t["audit"], f"{c['wall_s'] / 60:.1f}", f"{c['sets_checked_per_s']:.1f}",
           f"{c['sets_labelled_per_s']:.0f}", f"{100 * c['relaxation_share_of_labels']:.1f} %",
           f"{100 * c['agreement']:.1f} %", f"{c['size_bytes'] / 2**20:.0f} MiB"]
    return _table(["config", "workers", "(instance, hand) pairs", "sets labelled", "oracle checks", "wall min",
                   "checks / s", "labels / s", "labels by relaxation", "relaxation agrees with oracle", "disk"],
                  [row], 2)


#: Issue 9's dataset targets: every catalog training hand of 2 or 3 fingers at least this share valid of its
#: checked sets and this many stored valid sets; procedural 3-finger hands this share; the build this long.
TARGET_VALID, TARGET_STORED, TARGET_PROCEDURAL_3F, TARGET_WALL_S = 0.05, 1000, 0.02, 3600.0


def targets_markdown(c: dict[str, Any]) -> str:
    """The card's numbers against the dataset targets, met or missed, one line each."""
    lines = []
    for r in c["hands"]:
        if r["split"] != "train" or r["k"] not in (2, 3):
            continue
        rate = r["n_valid_checked"] / max(r["n_checked"], 1)
        if r["hand"].startswith("procedural"):
            if r["k"] == 3:
                ok = rate >= TARGET_PROCEDURAL_3F
                lines.append(f"- {r['hand']}: {100 * rate:.1f} % valid of checked (target "
                             f"{100 * TARGET_PROCEDURAL_3F:.0f} %): {'met' if ok else '**missed**'}")
            continue
        ok = rate >= TARGET_VALID and r["n_stored"] >= TARGET_STORED
        lines.append(f"- {r['hand']}: {100 * rate:.1f} % valid of checked, {r['n_stored']} stored (targets "
                     f"{100 * TARGET_VALID:.0f} %, {TARGET_STORED}): {'met' if ok else '**missed**'}")
    ok = c["agreement"] >= AGREEMENT_TARGET
    lines.append(f"- relaxation agreement {100 * c['agreement']:.1f} % (target {100 * AGREEMENT_TARGET:.0f} %): "
                 + ("met" if ok else "**missed** (training keeps the oracle's labels only, see above)"))
    ok = c["wall_s"] <= TARGET_WALL_S
    lines.append(f"- build time {c['wall_s'] / 60:.1f} min on {c['runs'][-1]['workers'] if c['runs'] else '?'} "
                 f"(target {TARGET_WALL_S / 60:.0f} min): {'met' if ok else '**missed**'}")
    return "\n".join(lines)


def compare_markdown(before: dict[str, Any], after: dict[str, Any]) -> str:
    """Valid rates and stored valid sets per (split, hand), ``before`` (an earlier build's card.json) -> this one."""
    old = {(r["split"], r["hand"]): r for r in before["hands"]}
    rows = []
    for r in after["hands"]:
        o = old.get((r["split"], r["hand"]))
        if o is None:
            continue
        rows.append([r["split"], r["hand"],
                     f"{_pct(o['n_valid_checked'], o['n_checked'])} -> {_pct(r['n_valid_checked'], r['n_checked'])}",
                     f"{o['n_stored']} -> {r['n_stored']}", f"{o['n_checked']} -> {r['n_checked']}"])
    return _table(["split", "hand", "valid of checked", "stored valid sets", "checked"], rows, 2)


def write_card(root: Path, out: Path | None = None, before: Path | None = None) -> tuple[Path, dict[str, Any]]:
    """Write ``card.md`` (or ``out``) and ``card.json`` beside the shards; returns the markdown path and numbers.
    ``before``: an earlier build's card.json, compared per hand at the end of the card."""
    c = collect(root)
    out = Path(out) if out is not None else Path(root) / "card.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    text = card_markdown(c) + f"\n## Against the targets\n\n{targets_markdown(c)}\n"
    if before is not None:
        b = json.loads(Path(before).read_text())
        text += (f"\n## Before -> after\n\nThis build against `{before}` (built "
                 f"{b['runs'][-1]['finished'] if b.get('runs') else '?'}, config {b['config'].get('name')}):\n\n"
                 f"{compare_markdown(b, c)}\n")
    out.write_text(text)
    (Path(root) / "card.json").write_text(json.dumps(c, indent=1, default=lambda o: float(np.asarray(o))) + "\n")
    return out, c
