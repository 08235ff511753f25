"""Registration cost of one hand, measured in a fresh process: load time and peak memory.

Run: ``python benchmarks/load_cost.py HAND`` with HAND a catalog name or ``high-poly:FACES`` (the
generated 16-DoF hand of :mod:`unigrasp.hands.sources.highpoly`, FACES per link); prints one JSON line.
``benchmarks/kinematics.py`` runs it per hand (optionally on an older source tree, for before/after).

Stages timed: load = open the bundle + :func:`load_hand` (fingers, pads); samples = the surface samples
(the hands layer's registration ends here); hulls = the grasp layer's collision model
(:func:`unigrasp.grasp.collision.collision_model`), measured apart because it is another layer's code.
Peak memory of a stage is the process's resident-set high-water mark during it minus the resident set
before it (Linux ``/proc/self/clear_refs`` resets the mark), so it counts C/C++ allocations (pinocchio,
MuJoCo, trimesh) too.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path


def _status_kb(key: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1])
    raise KeyError(key)


def main(spec: str) -> dict[str, object]:
    from unigrasp.grasp.collision import collision_model
    from unigrasp.hands.model.loader import load_hand
    from unigrasp.hands.sources.catalog import catalog, catalog_bundle

    tmp = tempfile.TemporaryDirectory()
    if spec.startswith("high-poly:"):
        from unigrasp.hands.sources.highpoly import write_high_poly_hand

        source: object = write_high_poly_hand(Path(tmp.name), faces_per_link=int(spec.split(":")[1]))
    elif spec not in catalog():
        raise SystemExit(f"unknown hand {spec!r}")
    rss0 = _status_kb("VmRSS")
    Path("/proc/self/clear_refs").write_text("5")  # reset VmHWM to the current resident set
    t = time.perf_counter()
    if spec.startswith("high-poly:"):
        hand = load_hand(source)  # type: ignore[arg-type]
    else:
        hand = load_hand(catalog_bundle(spec), catalog()[spec].options)
    t_load = time.perf_counter() - t
    hand.surface_samples  # noqa: B018 - the cached property is the work measured
    t_reg = time.perf_counter() - t
    peak = _status_kb("VmHWM") - rss0
    rss1 = _status_kb("VmRSS")
    Path("/proc/self/clear_refs").write_text("5")
    t = time.perf_counter()
    collision_model(hand)
    t_hulls = time.perf_counter() - t
    peak_hulls = _status_kb("VmHWM") - rss1
    tmp.cleanup()
    faces = [len(m.faces) for m in hand.link_meshes.values()]
    return {"hand": spec, "dof": hand.dof, "fingers": hand.n_fingers, "links_with_mesh": len(faces),
            "max_faces_per_link": max(faces), "total_faces": sum(faces), "load_s": t_load,
            "register_s": t_reg, "peak_mb": peak / 1024, "hulls_s": t_hulls, "hulls_peak_mb": peak_hulls / 1024}


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1])))
