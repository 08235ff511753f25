"""Automatic pads (contact frames) measured: every catalog hand and 200 procedural grippers.

Per finger, at the central configuration: the angle between the pad normal and the tip's closing
direction (:func:`unigrasp.hands.model.pads.closing_directions`), and whether the contact sits on an edge
(a face within EDGE_RADIUS_M of it whose normal is more than EDGE_DEG off the pad normal). The procedural
grippers also have the pads they were built with (:func:`pad_contacts`): the angle to that normal and the
distance to that point. Catalog hands are loaded with their entry's fingers but without any contact
frames the entry names, so the automatic rule is what is measured.

Run: ``python benchmarks/pads.py [--procedural 200]`` -> results/pads.json and the section "Pads" of
docs/RESULTS.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np
import trimesh
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import write_json, write_section

from unigrasp.hands.model.hand import Hand
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.model.options import HandOptions
from unigrasp.hands.model.pads import TURN_RAD, closing_directions, pad_mesh, tip_centroids
from unigrasp.hands.sources.catalog import catalog, catalog_bundle
from unigrasp.hands.sources.procedural import generate_gripper, sample_spec
from unigrasp.hands.sources.procedural_spec import pad_contacts

EDGE_RADIUS_M = 0.002
EDGE_DEG = 30.0


def _deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cos = np.einsum("ki,ki->k", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def measure(hand: Hand) -> dict[str, list[float] | list[bool]]:
    """Per finger: angle (deg) of the pad normal to the closing direction and to the contacts' centroid,
    whether the rule took the finger as curling, and whether the contact is on an edge."""
    tree, x0 = hand.tree, hand.central
    R, p = tree.link_poses(x0[None])
    idx = hand.tip_links
    pads = [pad_mesh(hand.link_meshes[tree.link_names[i]]) for i in idx]
    local = tip_centroids(pads)
    centre = (np.einsum("kij,kj->ki", R[0, idx], local) + p[0, idx]).mean(0)
    closing, turn = closing_directions(tree, idx, local, centre, x0)
    normal = np.einsum("kij,kj->ki", R[0, idx], hand.tip_normals)
    contact = np.einsum("kij,kj->ki", R[0, idx], hand.tip_offsets) + p[0, idx]
    to_centre = contact.mean(0) - contact
    edge = []
    for k, mesh in enumerate(pads):
        tri = mesh.triangles
        closest = trimesh.triangles.closest_point(tri, np.repeat(hand.tip_offsets[k][None], len(tri), axis=0))
        d = np.linalg.norm(closest - hand.tip_offsets[k], axis=1)
        near = mesh.face_normals[d < EDGE_RADIUS_M]
        off = _deg(near, np.repeat(hand.tip_normals[k][None], len(near), axis=0))
        edge.append(bool(len(off) and off.max() > EDGE_DEG))
    return {"closing_deg": _deg(normal, closing).round(2).tolist(),
            "centre_deg": _deg(normal, to_centre).round(2).tolist(),
            "curling": (turn > TURN_RAD).tolist(), "on_edge": edge}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--procedural", type=int, default=200, help="grippers 0, 10, 20, ... of the 2000")
    args = ap.parse_args()
    rows = []
    for name, entry in catalog().items():
        hand = load_hand(catalog_bundle(name), dataclasses.replace(entry.options, contact_frames={}))
        rows.append({"hand": name, **measure(hand)})
    proc = []
    for i in tqdm(range(0, 10 * args.procedural, 10), desc="procedural", unit="hand"):
        name, urdf = generate_gripper(i)
        hand = load_hand(urdf.encode(), HandOptions(name=name), filename=f"{name}.urdf")
        pts, nrm = pad_contacts(sample_spec(i))
        m = measure(hand)
        proc.append({"hand": name, **m, "truth_deg": _deg(hand.tip_normals, nrm).round(2).tolist(),
                     "truth_mm": (np.linalg.norm(hand.tip_offsets - pts, axis=1) * 1e3).round(2).tolist()})
    write_json("pads", {"catalog": rows, "procedural": proc})

    def stats(values: list[float]) -> str:
        v = np.asarray(values)
        return f"{np.median(v):.1f} / {np.percentile(v, 95):.1f} / {v.max():.1f}"

    def per(values: list[float]) -> str:
        return ", ".join(f"{a:.0f}" for a in values)

    table = ["| hand | fingers | curling (rule) | pad normal vs closing direction, deg | vs the contacts' centroid, "
             "deg | contacts on an edge |", "|---|---:|---:|---|---|---:|"]
    for r in rows:
        table.append(f"| {r['hand']} | {len(r['closing_deg'])} | {sum(r['curling'])} | {per(r['closing_deg'])} "
                     f"| {per(r['centre_deg'])} | {sum(r['on_edge'])} |")
    allp = [a for r in proc for a in r["closing_deg"]]
    table += ["", f"Procedural grippers ({len(proc)}, {sum(len(r['closing_deg']) for r in proc)} fingers; "
              "median / 95th percentile / max):", "",
              "| measure | value |", "|---|---|",
              f"| pad normal vs closing direction, deg | {stats(allp)} |",
              f"| pad normal vs closing direction, curling fingers, deg | "
              f"{stats([a for r in proc for a, c in zip(r['closing_deg'], r['curling'], strict=True) if c])} |",
              f"| pad normal vs the contacts' centroid, other fingers, deg | "
              f"{stats([a for r in proc for a, c in zip(r['centre_deg'], r['curling'], strict=True) if not c])} |",
              f"| pad normal vs the generator's pad normal, deg | {stats([a for r in proc for a in r['truth_deg']])} |",
              f"| contact vs the generator's pad point, mm | {stats([a for r in proc for a in r['truth_mm']])} |",
              f"| fingers with the normal more than 30 deg off the generator's | "
              f"{sum(a > 30 for r in proc for a in r['truth_deg'])} |",
              f"| contacts on an edge | {sum(e for r in proc for e in r['on_edge'])} |"]
    write_section("Pads", "python benchmarks/pads.py", "\n".join(table))
    print("\n".join(table))


if __name__ == "__main__":
    main()
