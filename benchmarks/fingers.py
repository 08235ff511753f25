"""Automatic finger detection measured: every catalog hand (without its named fingers), the 2000
procedural grippers and 200 linkage grippers, against the fingertips they are known to have.

Run: ``python benchmarks/fingers.py`` -> results/fingers.json and the section "Finger detection" of
docs/RESULTS.md.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import write_json, write_section

from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.model.options import HandOptions
from unigrasp.hands.sources.catalog import catalog, catalog_bundle
from unigrasp.hands.sources.linkage import generate_linkage_gripper
from unigrasp.hands.sources.procedural import generate_gripper, sample_spec

N_PROCEDURAL, N_LINKAGE = 2000, 200


def main() -> None:
    rows = []
    for name, entry in catalog().items():
        options = dataclasses.replace(entry.options, fingers=None, finger_names=None, contact_frames={})
        hand = load_hand(catalog_bundle(name), options)
        found = sorted(f.tip_link for f in hand.fingers)
        rows.append({"hand": name, "expected": sorted(entry.options.fingers or ()), "found": found,
                     "ok": found == sorted(entry.options.fingers or ())})
    proc_bad = []
    for i in tqdm(range(N_PROCEDURAL), desc="procedural", unit="hand"):
        name, urdf = generate_gripper(i)
        hand = load_hand(urdf.encode(), HandOptions(name=name), filename=f"{name}.urdf")
        expected = [f"finger{k}_tip" for k in range(sample_spec(i).n_fingers)]
        if [f.tip_link for f in hand.fingers] != expected:
            proc_bad.append(name)
    link_bad = []
    for i in tqdm(range(N_LINKAGE), desc="linkage", unit="hand"):
        name, urdf = generate_linkage_gripper(i)
        hand = load_hand(urdf.encode(), HandOptions(name=name), filename=f"{name}.urdf")
        if [f.tip_link for f in hand.fingers] != ["left_jaw", "right_jaw"]:
            link_bad.append(name)
    write_json("fingers", {"catalog": rows, "procedural": {"n": N_PROCEDURAL, "wrong": proc_bad},
                           "linkage": {"n": N_LINKAGE, "wrong": link_bad}})
    table = ["| hands | checked | fingertips found as expected |", "|---|---:|---:|",
             f"| catalog (fingers not named) | {len(rows)} | {sum(r['ok'] for r in rows)} |",
             f"| procedural grippers 0-{N_PROCEDURAL - 1} | {N_PROCEDURAL} | {N_PROCEDURAL - len(proc_bad)} |",
             f"| 4-bar linkage grippers 0-{N_LINKAGE - 1} | {N_LINKAGE} | {N_LINKAGE - len(link_bad)} |", "",
             "Catalog hands whose fingers were not found: "
             + (", ".join(r["hand"] for r in rows if not r["ok"]) or "none") + ". Before the linkage rule, "
             "robotiq-2f-85 and robotiq-2f-140 were found with 4 fingers (tips on the inner knuckles) and every "
             "linkage gripper with 4."]
    write_section("Finger detection", "python benchmarks/fingers.py", "\n".join(table))
    print("\n".join(table))


if __name__ == "__main__":
    main()
