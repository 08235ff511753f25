"""Register a catalog hand with a running UniGrasp server, grasp a rendered object, draw the grasps.

    unigrasp serve &                                    # in another terminal
    python examples/grasp_catalog_hand.py --hand panda-hand --object proc_box_0000 -o grasps.png

Needs the `data` extra (catalog hands, objects), `viz` (the picture) and `client` (httpx).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from unigrasp.client import UniGraspClient
from unigrasp.clouds.objects.instances import object_instance
from unigrasp.grasp.render import render_grasps
from unigrasp.grasp.response import Grasp, pose_from_json
from unigrasp.hands.model.export import export_options, export_zip
from unigrasp.hands.sources.catalog import load_catalog_hand


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--url", default="http://127.0.0.1:8000", help="the server")
    ap.add_argument("--hand", default="panda-hand", help="a catalog hand (unigrasp hands list)")
    ap.add_argument("--object", default="proc_box_0000", help="an object id (proc_box_0000, bullet_042, ...)")
    ap.add_argument("--scale", type=int, default=1, help="object size index 0..4 (longest side 5..25 cm)")
    ap.add_argument("--top-k", type=int, default=4)
    ap.add_argument("--timeout-ms", type=int, default=10000)
    ap.add_argument("-o", "--out", type=Path, default=Path("grasps.png"), help="picture to write")
    args = ap.parse_args()

    hand = load_catalog_hand(args.hand)  # the catalog hand, exported as a user would upload it
    cloud = object_instance(args.object, args.scale).cloud()  # 8 views around the object on a table
    with UniGraspClient(args.url) as client:
        registered = client.register_hand(export_zip(hand), filename=f"{args.hand}.zip", options=export_options(hand))
        result = client.grasps(registered["id"], cloud.points, cloud.normals, top_k=args.top_k,
                               timeout_ms=args.timeout_ms, support_plane=([0.0, 0.0, 1.0], 0.0))
    print(json.dumps({"hand": registered["id"], "grasps": len(result["grasps"]), "stats": result["stats"],
                      "timing_ms": result["timing_ms"]}, indent=2))
    independent = hand.tree.independent
    grasps = []
    for g in result["grasps"]:
        R, t = pose_from_json(g["hand_pose"])  # type: ignore[arg-type]
        q = g["joint_positions"] or {}
        x = np.array([q[j] for j in independent])
        grasps.append(Grasp(np.array([c["index"] for c in g["contacts"]]), R, t, x, g["quality"], g["score"],
                            (g["ik_error_mm"] or 0.0) / 1e3))
    title = f"{args.hand} on {args.object}: {len(grasps)} grasp(s), {result['timing_ms']['total']:.0f} ms"
    print(render_grasps(hand, cloud.points, cloud.normals, grasps, args.out, title=title))


if __name__ == "__main__":
    main()
