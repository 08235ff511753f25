"""How many oracle labels change between two builds of one dataset config: the heuristic rows (the instance's
force-closure sets, the same in both builds) that the oracle checked in both, per hand.

Run: ``python benchmarks/label_flips.py --before data/dataset/cpu-r1 --after data/dataset/cpu`` ->
results/label_flips.json and the section "Label changes between builds" of docs/RESULTS.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import h5py  # noqa: E402
import numpy as np  # noqa: E402

from benchmarks.common import machine, write_json, write_section  # noqa: E402
from training.data.generate import SOURCE_ORACLE  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", type=Path, required=True)
    ap.add_argument("--after", type=Path, required=True)
    args = ap.parse_args()
    counts: dict[str, np.ndarray] = {}  # both checked, valid -> invalid, invalid -> valid
    for path in sorted((args.after / "pairs").glob("*/*/*.h5")):
        old = args.before / path.relative_to(args.after)
        if not old.is_file():
            continue
        with h5py.File(path, "r") as f2, h5py.File(old, "r") as f1:
            for h in f2:
                if h not in f1 or int(f1[h].attrs["n_heuristic"]) != int(f2[h].attrs["n_heuristic"]):
                    continue
                n = int(f2[h].attrs["n_heuristic"])
                both = (f1[h]["source"][:n] == SOURCE_ORACLE) & (f2[h]["source"][:n] == SOURCE_ORACLE)
                l1, l2 = f1[h]["label"][:n] == 1, f2[h]["label"][:n] == 1
                key = f"procedural {int(f2[h].attrs['k'])}-finger" if h.startswith("proc") else h
                counts.setdefault(key, np.zeros(5, dtype=np.int64))
                valid2 = f2[h]["valid"]
                distal = int((valid2["pad"][()] == 1).sum()) if "pad" in valid2 else 0
                counts[key] += [both.sum(), (both & l1 & ~l2).sum(), (both & ~l1 & l2).sum(),
                                len(valid2["rows"]), distal]
    rows = [{"hand": h, "checked_in_both": int(c[0]), "valid_to_invalid": int(c[1]), "invalid_to_valid": int(c[2]),
             "stored_after": int(c[3]), "stored_after_distal": int(c[4])}
            for h, c in sorted(counts.items())]
    total = np.sum([[r["checked_in_both"], r["valid_to_invalid"], r["invalid_to_valid"], r["stored_after"],
                     r["stored_after_distal"]] for r in rows], axis=0)
    write_json("label_flips", {"machine": machine(), "before": str(args.before), "after": str(args.after),
                               "rows": rows})
    lines = ["| hand | sets checked in both | valid -> invalid | invalid -> valid | stored valid after | of them, "
             "distal pads |", "|---|---:|---:|---:|---:|---:|"]
    lines += [f"| {r['hand']} | {r['checked_in_both']} | {r['valid_to_invalid']} | {r['invalid_to_valid']} | "
              f"{r['stored_after']} | {r['stored_after_distal']} |" for r in rows]
    lines.append(f"| all | {total[0]} | {total[1]} | {total[2]} | {total[3]} | {total[4]} |")
    text = (f"The oracle's verdicts on the same candidate sets in two builds of the config: `{args.before}` and "
            f"`{args.after}`, on the heuristic rows both builds checked. Of {total[0]} sets, {total[1]} valid ones "
            f"became invalid and {total[2]} invalid ones valid. 'Stored valid after': the valid sets the second "
            "build stores with their IK solution (all rows, proposals included), and of them those whose "
            "solution touches with the pads' distal points (`valid/pad`, labels revision 3).\n\n"
            + "\n".join(lines))
    write_section("Label changes between builds",
                  f"python benchmarks/label_flips.py --before {args.before} --after {args.after}", text)
    print(text)


if __name__ == "__main__":
    main()
