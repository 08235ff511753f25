"""ONNX Runtime latency of object encoder + PSSN per finger count and K, on 2 threads (DESIGN section 9).

    python benchmarks/network.py --k 256 --fingers 2 3 4 5 [--k 1024] [--results]

Weights do not change the work, so each (N, K) graph is exported from random (calibrated) weights into a
temporary folder. Timed: the network call as the ranker makes it (FPS indices in numpy + the session) and
the session alone, on a rendered 2048-point box, batch of one. Also parameters and ONNX file sizes.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import time_call, write_json, write_section


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--k", type=int, action="append", help="K at every stage (repeatable; default 256)")
    ap.add_argument("--fingers", type=int, nargs="+", default=[2, 3, 4, 5])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--results", action="store_true", help="also write the table to docs/RESULTS.md")
    args = ap.parse_args()
    import torch

    from model_export.bundle import _fixture_hand_clouds, calibrate_untrained
    from model_export.export import export_gripper_encoder, export_pssn
    from model_export.parity import fixture_clouds, session
    from training.models.autoencoder import GripperAutoencoder
    from training.models.config import PSSNConfig
    from training.models.pssn import PSSN
    from unigrasp.inference.network_io import network_inputs

    clouds = fixture_clouds()
    pts, nrm = clouds["box"]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        torch.manual_seed(0)
        enc = GripperAutoencoder().encoder.eval()
        enc_path = export_gripper_encoder(enc, Path(tmp) / "enc.onnx")
        hand_clouds = _fixture_hand_clouds(1)[0]
        es = session(enc_path, args.threads)
        hand = es.run(None, {"clouds": hand_clouds})[0]
        emb = time_call(lambda: es.run(None, {"clouds": hand_clouds}), repeat=args.repeat)
        rows.append({"model": "gripper_encoder", "configurations": len(hand_clouds), "bytes": enc_path.stat().st_size,
                     "parameters": sum(p.numel() for p in enc.parameters()), "session": emb})
        for k in args.k or [256]:
            for n in args.fingers:
                torch.manual_seed(n)
                net = PSSN(PSSNConfig(n_fingers=n, ks=[k], normals_input=True, set_geometry=True,
                                  masks="recall")).eval()
                calibrate_untrained(net, clouds, [hand])
                path = export_pssn(net, Path(tmp) / f"p{n}_{k}.onnx", torch.from_numpy(pts))
                s = session(path, args.threads)
                feeds = network_inputs(pts, hand, net.cfg.encoder.npoints, nrm)
                whole = time_call(lambda: s.run(None, network_inputs(pts, hand, net.cfg.encoder.npoints, nrm)),  # noqa: B023
                                  repeat=args.repeat)
                alone = time_call(lambda: s.run(None, feeds), repeat=args.repeat)  # noqa: B023
                unmasked = int((s.run(None, feeds)[1] > -1e8).sum())
                rows.append({"model": f"pssn_{n}f", "n_fingers": n, "k": k, "bytes": path.stat().st_size,
                             "parameters": sum(p.numel() for p in net.parameters()), "with_fps": whole,
                             "session": alone, "unmasked_sets": unmasked})
                print(rows[-1], flush=True)
    write_json("network_latency", {"threads": args.threads, "cloud_points": len(pts), "rows": rows})
    if args.results:
        lines = ["| model | N | K | parameters | ONNX MB | ms (FPS + session), median | ms session, median |",
                 "| --- | --- | --- | --- | --- | --- | --- |"]
        for r in rows:
            w = r.get("with_fps", r["session"])
            lines.append(f"| {r['model']} | {r.get('n_fingers', '')} | {r.get('k', '')} | {r['parameters']:,} | "
                         f"{r['bytes'] / 1e6:.1f} | {w['median_ms']:.0f} | {r['session']['median_ms']:.0f} |")
        write_section("Network latency (ONNX Runtime, random weights)",
                      "python benchmarks/network.py " + " ".join(sys.argv[1:]), "\n".join(lines))


if __name__ == "__main__":
    main()
