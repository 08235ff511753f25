"""The service under load, over real HTTP to a real uvicorn process (benchmarks/service.py).

    python benchmarks/service.py [--requests 12] [--timeout-ms 5000] [--objects 6] [--models models]

Measures, on this machine:
- registration time of every catalog hand (POST /v1/hands with its exported bundle, a fresh store);
- POST grasps latency at L = 2048, top 10, per method (the network, ``pssn``, when the models folder has
  a model for the hand's finger count, and the analytic ``baseline``, in the same run on the same server),
  for a 2-, 3- and 5-finger hand at concurrency 1 and 4: p50 / p99 of the client-side wall time, and the
  medians of the server's split (preprocess, ranking, verification); grasps found and how often the budget ran out;
- requests per second at concurrency 4.
Clouds: 8-view renderings of held-out (test split) objects. Writes results/service.json and the
"Service" section of docs/RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx
import numpy as np
from common import ROOT, held_out_clouds, write_json, write_section

from unigrasp.hands.model.export import export_options, export_zip
from unigrasp.hands.sources.catalog import catalog, load_catalog_hand
from unigrasp.hands.sources.heldout import HELD_OUT_HANDS, held_out_zip

#: The hands of the latency table: fingers -> catalog name.
LATENCY_HANDS = {2: "panda-hand", 3: "allegro-3f", 4: "allegro", 5: "shadow"}


def start_server(data_dir: Path, log: Path, models: Path | None = None,
                 settings: dict[str, str] | None = None) -> tuple[subprocess.Popen[bytes], str]:
    """uvicorn with the service on a fresh store; ``settings``: more UNIGRASP_ variables for it (the caller's
    own are not passed on)."""
    port = 18000 + os.getpid() % 1000
    env = {k: v for k, v in os.environ.items() if not k.startswith("UNIGRASP_")}
    env.update({"UNIGRASP_DATA_DIR": str(data_dir), "UNIGRASP_MAX_QUEUE": "64",
                "UNIGRASP_MODELS_DIR": str(models or ""), **(settings or {})})
    proc = subprocess.Popen([sys.executable, "-m", "uvicorn", "--factory", "service.app:create_app", "--port",
                             str(port), "--log-level", "warning"], cwd=ROOT, env=env, stdout=log.open("wb"),
                            stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    for _ in range(1200):
        try:
            if httpx.get(url + "/healthz", timeout=1).status_code == 200:
                return proc, url
        except httpx.HTTPError:
            time.sleep(0.1)
    raise SystemExit(f"the server did not start: {log.read_text()[-2000:]}")


def pssn_finger_counts(served: dict[str, Any]) -> set[int]:
    """The finger counts the server's network covers, from its /v1/models body."""
    return set((served.get("pssn") or {}).get("finger_counts") or [])


def clouds(n: int) -> list[dict[str, Any]]:
    """8-view clouds (L = 2048, mesh normals) of n held-out objects at their 10 cm scale."""
    return [{"id": i, "points": p.tolist(), "normals": nrm.tolist()} for i, p, nrm in held_out_clouds(n)]


def uploads() -> Iterator[tuple[str, bytes, dict[str, Any] | None, bool]]:
    """(name, zip bytes, options or None, held out) of every hand the benchmark registers: the catalog hands as
    their exported bundle with its options, then the held-out hands as the vendor's own files zipped as a user
    would, with no options but the root link of a hand cut out of a robot."""
    for name in catalog():
        hand = load_catalog_hand(name)
        yield name, export_zip(hand), export_options(hand), False
    for name, entry in HELD_OUT_HANDS.items():
        yield name, held_out_zip(name), {"root_link": entry.root_link} if entry.root_link else None, True


def register_all(url: str) -> tuple[list[dict[str, Any]], dict[str, str]]:
    rows, ids = [], {}
    with httpx.Client(base_url=url, timeout=300) as c:
        for name, data, options, held_out in uploads():  # each made before its clock starts
            form = {"options": json.dumps(options)} if options is not None else {}
            t0 = time.perf_counter()
            r = c.post("/v1/hands", files={"file": (f"{name}.zip", data)}, data=form)
            ms = (time.perf_counter() - t0) * 1e3
            assert r.status_code == 201, r.text
            h = r.json()
            ids[name] = h["id"]
            rows.append({"hand": name, "fingers": h["n_fingers"], "dof": h["dof"], "bundle_kib": len(data) / 1024,
                         "register_ms": ms} | ({"held_out": True} if held_out else {}))
    return rows, ids


def latency(url: str, hid: str, cloud_set: list[dict[str, Any]], requests: int, concurrency: int,
            timeout_ms: int, method: str = "baseline") -> dict[str, Any]:
    bodies = [{"points": cloud_set[i % len(cloud_set)]["points"], "normals": cloud_set[i % len(cloud_set)]["normals"],
               "top_k": 10, "method": method, "timeout_ms": timeout_ms, "seed": i,
               "support_plane": {"normal": [0, 0, 1], "offset": 0.0}} for i in range(requests)]

    # One keep-alive client per concurrent caller, made before the clock starts, as a robot's client holds one:
    # building an httpx client (its SSL context) costs about 28 ms, the client's time, not the service's.
    clients: queue.Queue[httpx.Client] = queue.Queue()
    for _ in range(concurrency):
        clients.put(httpx.Client(base_url=url, timeout=120))

    # The bodies are encoded before the clock too, as a client with its cloud in hand sends bytes: Python's json
    # takes about 8 ms for 2048 points with normals (the encode_ms column), a client's cost that depends on its
    # language, not the service's.
    encoded, encode_ms = [], []
    for body in bodies:
        t0 = time.perf_counter()
        encoded.append(json.dumps(body).encode())
        encode_ms.append((time.perf_counter() - t0) * 1e3)
    headers = {"content-type": "application/json"}

    def one(raw: bytes) -> tuple[float, dict[str, Any]]:
        c = clients.get()
        try:
            t0 = time.perf_counter()
            r = c.post(f"/v1/hands/{hid}/grasps", content=raw, headers=headers)
            wall = (time.perf_counter() - t0) * 1e3
        finally:
            clients.put(c)
        assert r.status_code == 200, r.text
        return wall, r.json()

    t0 = time.perf_counter()
    with ThreadPoolExecutor(concurrency) as pool:
        results = list(pool.map(one, encoded))
    elapsed = time.perf_counter() - t0
    while not clients.empty():
        clients.get().close()
    wall = np.array([w for w, _ in results])
    split = {k: float(np.median([r["timing_ms"][k] for _, r in results]))
             for k in ("preprocess", "network", "ik", "total")}
    split["client_encode"] = float(np.median(encode_ms))
    return {"method": method, "concurrency": concurrency, "requests": requests,
            "p50_ms": float(np.percentile(wall, 50)),
            "p99_ms": float(np.percentile(wall, 99)), "rps": requests / elapsed, "split_median_ms": split,
            "grasps_median": float(np.median([len(r["grasps"]) for _, r in results])),
            "top10_found": float(np.mean([len(r["grasps"]) >= 10 for _, r in results])),
            "timed_out": float(np.mean([r["stats"]["timed_out"] for _, r in results]))}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--requests", type=int, default=12, help="grasp requests per hand and concurrency")
    ap.add_argument("--timeout-ms", type=int, default=5000)
    ap.add_argument("--objects", type=int, default=6, help="held-out objects whose clouds are sent")
    ap.add_argument("--models", type=Path, default=ROOT / "models",
                    help="models folder the server loads ('' for the baseline only)")
    ap.add_argument("--hands", nargs="+", default=None,
                    help="catalog or held-out hands whose grasp rows are measured (default: one per finger count, "
                         + ", ".join(LATENCY_HANDS.values()) + ")")
    ap.add_argument("--concurrency", type=int, nargs="+", default=[1, 4])
    ap.add_argument("--name", default="service",
                    help="results/<name>.json; only the default also writes docs/RESULTS.md (a candidate's run "
                         "stays apart from the shipped models' table)")
    ap.add_argument("--set", nargs="+", default=[], metavar="UNIGRASP_X=VALUE",
                    help="server settings for this run (e.g. UNIGRASP_ONNX_THREADS=1)")
    args = ap.parse_args()
    settings = dict(kv.split("=", 1) for kv in args.set)
    if any(not k.startswith("UNIGRASP_") for k in settings):
        ap.error("--set takes UNIGRASP_ variables")
    models = args.models if args.models and (args.models / "manifest.json").is_file() else None
    with tempfile.TemporaryDirectory() as tmp:
        proc, url = start_server(Path(tmp) / "data", Path(tmp) / "server.log", models, settings)
        try:
            served = httpx.get(url + "/v1/models", timeout=30).json()
            pssn_fingers = pssn_finger_counts(served)
            reg, ids = register_all(url)
            cloud_set = clouds(args.objects)
            lat = []
            fingers = {r["hand"]: r["fingers"] for r in reg}
            for name in args.hands or LATENCY_HANDS.values():
                k = fingers[name]
                for method in (["pssn"] if k in pssn_fingers else []) + ["baseline"]:
                    latency(url, ids[name], cloud_set, 2, 1, args.timeout_ms, method)  # warm hand and caches
                    for conc in args.concurrency:
                        row = latency(url, ids[name], cloud_set, args.requests, conc, args.timeout_ms, method)
                        lat.append({"hand": name, "fingers": k, **row})
                        print(json.dumps(lat[-1]))
        finally:
            proc.terminate()
            proc.wait(30)
    payload = {"requests": args.requests, "timeout_ms": args.timeout_ms, "objects": args.objects,
               "models": str(models) if models else None, "pssn_fingers": sorted(pssn_fingers),
               "registration": reg, "latency": lat, "hands": args.hands, "concurrency": args.concurrency,
               "settings": settings}
    write_json(args.name, payload)
    if args.name == "service":
        report(payload)


def report(payload: dict[str, Any]) -> None:
    """The "Service" section of docs/RESULTS.md from a results/service.json payload."""
    reg, lat, requests, timeout_ms = payload["registration"], payload["latency"], payload["requests"], payload[
        "timeout_ms"]
    table = ["Registration (POST /v1/hands, fresh store; client wall time): catalog hands as their exported bundle "
             "with its options, the held-out hands (marked) as the vendor's own files zipped, with no options but a "
             "hand's root link where it is cut out of a robot:", "",
             "| hand | fingers | DoF | bundle KiB | register ms |", "| --- | --- | --- | --- | --- |"]
    table += [f"| {r['hand']}{' (held out)' if r.get('held_out') else ''} | {r['fingers']} | {r['dof']} "
              f"| {r['bundle_kib']:.0f} | {r['register_ms']:.0f} |" for r in reg]
    covered = ", ".join(map(str, payload.get("pssn_fingers") or [])) or "none"
    table += ["", f"POST grasps, L = 2048 (held-out objects, 8-view clouds with normals), top 10, "
              f"timeout {timeout_ms} ms, {requests} requests per row; server workers = CPUs; the network (pssn) "
              f"for the finger counts the models cover ({covered}):",
              "",
              "| hand | fingers | method | concurrency | p50 ms | p99 ms | req/s | server ms | preprocess | ranking "
              "| verification | grasps (median) | 10 found | budget ran out |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in lat:
        s = r["split_median_ms"]
        table.append(f"| {r['hand']} | {r['fingers']} | {r.get('method', 'baseline')} | {r['concurrency']} "
                     f"| {r['p50_ms']:.0f} | {r['p99_ms']:.0f} | "
                     f"{r['rps']:.2f} | {s.get('total', float('nan')):.0f} | {s['preprocess']:.0f} | "
                     f"{s['network']:.0f} | {s['ik']:.0f} | "
                     f"{r['grasps_median']:.0f} | {100 * r['top10_found']:.0f} % | {100 * r['timed_out']:.0f} % |")
    for method in ("pssn", "baseline"):
        three = next((r for r in lat if r["fingers"] == 3 and r["concurrency"] == 1
                      and r.get("method", "baseline") == method), None)
        if three is not None:
            meets = three["p50_ms"] <= 150 and three["p99_ms"] <= 400
            table += ["", f"3 fingers, method {method}, concurrency 1, against the target (p50 <= 150 ms, p99 <= 400 "
                      f"ms): p50 {three['p50_ms']:.0f} ms, p99 {three['p99_ms']:.0f} ms: "
                      f"{'meets it' if meets else 'misses it'}; all 10 grasps found in "
                      f"{100 * three['top10_found']:.0f} % of requests."]
    encode = [r["split_median_ms"]["client_encode"] for r in lat if "client_encode" in r["split_median_ms"]]
    table += ["", "Client wall time (p50, p99): sending the request's JSON bytes over one keep-alive connection per "
                  "concurrent client and reading the answer; the bytes are encoded before the clock"
              + (f" (Python's json took a median of {np.median(encode) :.0f} ms for one body, the client's cost)"
                 if encode else "") + ". 'server ms': the response's own timing_ms.total, medians; preprocess, "
                  "ranking and verification are its parts."]
    command = "python benchmarks/service.py" + (f" --requests {requests}" if requests != 12 else "") + (
        f" --timeout-ms {timeout_ms}" if timeout_ms != 5000 else "") + (
        " --hands " + " ".join(payload["hands"]) if payload.get("hands") else "") + (
        " --concurrency " + " ".join(map(str, payload["concurrency"]))
        if payload.get("concurrency", [1, 4]) != [1, 4] else "")
    write_section("Service", command, "\n".join(table))


if __name__ == "__main__":
    main()
