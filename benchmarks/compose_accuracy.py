"""results/accuracy.json from the shipped models' runs of benchmarks/accuracy.py, one file per build or finger count.

The rows of the files are merged (a row measured in two files is an error: say which one stands), each file's runs
are kept with the file they came from, and the section "PSSN accuracy, shipped models" of docs/RESULTS.md gets the
paper-form table per finger count (:func:`benchmarks.accuracy.table`) and, per file, the build its rows are on::

    python benchmarks/compose_accuracy.py results/accuracy_s33_final_2f.json results/accuracy_s33_final_3f.json \\
        results/accuracy_s31_onpolicy_heldout_3f.json results/accuracy_s32_many_final.json \\
        results/accuracy_s32_heldout_many.json results/accuracy_s33_tiago.json

models/manifest.json records results/accuracy.json as the models' measured accuracy (``unigrasp export --add
--accuracy results/accuracy.json`` with no ``--pssn`` updates that record alone).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.accuracy import table
from benchmarks.common import from_root, publish

SECTION = "PSSN accuracy, shipped models"


def compose(files: list[Path]) -> dict[str, Any]:
    """The merged ``rows`` and the ``runs`` of ``files`` (each run with its ``file``), rows in two files refused."""
    rows: dict[str, Any] = {}
    runs: list[dict[str, Any]] = []
    came_from: dict[str, str] = {}
    for f in files:
        d = json.loads(from_root(f).read_text())
        twice = sorted(set(d["rows"]) & set(rows))
        if twice:
            raise ValueError(f"{f}: rows already in {came_from[twice[0]]}: {', '.join(twice)}")
        rows.update(d["rows"])
        came_from.update({k: str(f) for k in d["rows"]})
        runs += [dict(r, file=str(f)) for r in d.get("runs", [])]
    return {"rows": rows, "runs": runs}


INTRO = ("The shipped networks on builds that chose none of them. This is results/accuracy.json, the file "
         "models/manifest.json records as the models' measured accuracy (`unigrasp export --out models --add "
         "--accuracy results/accuracy.json`). The same rows with intervals and the baseline in the service's orders: "
         "section \"Final test\". The next section is the history: each candidate on the build that chose it.")


def markdown(result: dict[str, Any]) -> str:
    lines = [INTRO, "", table(result), "", "The rows' builds (test split) and runs:"]
    for r in result["runs"]:
        lines.append(f"- {r['file']}: `{r['dataset']}`, `python benchmarks/accuracy.py {' '.join(r['argv'])}`")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("files", nargs="+", type=Path, help="results/accuracy_<name>.json of the shipped models")
    ap.add_argument("--name", default="accuracy", help="results/<name>.json")
    args = ap.parse_args()
    result = compose(args.files)
    publish(args.name, SECTION, result, markdown(result))
    print(markdown(result))


if __name__ == "__main__":
    main()
