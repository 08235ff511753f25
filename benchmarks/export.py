"""Exported bundles of the catalog hands: zip size, meshes, faces, and the round-trip FK error.

Run: ``python benchmarks/export.py`` -> results/export.json and the section "Hand export" of
docs/RESULTS.md.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import write_json, write_section

from unigrasp.hands.model.export import export_options, export_zip
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.model.options import options_from_api
from unigrasp.hands.sources.catalog import catalog, load_catalog_hand


def main() -> None:
    rows = []
    for name in catalog():
        hand = load_catalog_hand(name)
        data = export_zip(hand)
        back = load_hand(data, options_from_api(export_options(hand)), filename="hand.zip")
        x = np.random.default_rng(0).uniform(hand.lower, hand.upper, size=(64, hand.dof))
        idx = np.array([back.tree.link_index(n) for n in hand.tree.link_names])
        Ra, pa = hand.link_poses(x)
        Rb, pb = back.tree.link_poses(x, idx)
        err = float(max(np.abs(Ra - Rb).max(), np.abs(pa - pb).max()))
        rows.append({"hand": name, "zip_kib": len(data) / 1024, "meshes": len(hand.link_meshes),
                     "faces": sum(len(m.faces) for m in hand.link_meshes.values()), "fk_error": err})
        print(f"{name:16s} {len(data) / 1024:8.1f} KiB, FK error {err:.1e}")
    write_json("export", {"hands": rows})
    table = ["| hand | zip (KiB) | link meshes | faces | max FK difference after reload |",
             "|---|---:|---:|---:|---:|"]
    table += [f"| {r['hand']} | {r['zip_kib']:.1f} | {r['meshes']} | {r['faces']} | {r['fk_error']:.1e} |"
              for r in rows]
    table += ["", "`export_zip` (hand.urdf + one binary STL per link, deflated) reloaded with `export_options`; FK of "
              "every link at 64 random configurations, rotation entries and metres."]
    write_section("Hand export", "python benchmarks/export.py", "\n".join(table))


if __name__ == "__main__":
    main()
