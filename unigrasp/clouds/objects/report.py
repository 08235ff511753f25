"""Regenerate docs/objects/: the list of skipped objects and a picture of example clouds.

``python -m unigrasp.clouds.objects.report`` writes both; ``--no-survey`` only the picture.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from unigrasp.clouds.objects.bullet import bullet_ids
from unigrasp.clouds.objects.instances import object_instance, survey
from unigrasp.clouds.objects.procedural import procedural_ids
from unigrasp.clouds.plot import plot_clouds

DOCS = Path(__file__).resolve().parents[3] / "docs" / "objects"

#: The objects of the picture: three Bullet objects and three procedural kinds, at scale index 2 (15 cm).
EXAMPLES = ("bullet_000", "bullet_042", "bullet_512", "proc_superquadric_0003", "proc_hull_0001", "proc_capsule_0002")


def write_skipped(out: Path = DOCS / "skipped.md") -> tuple[Path, dict[str, str], float]:
    """Load every object, write the skipped ones and why as markdown; returns path, skipped and seconds."""
    t0 = time.perf_counter()
    ids = bullet_ids() + procedural_ids()
    broken = survey(ids)
    seconds = time.perf_counter() - t0
    lines = [
        "# Skipped objects",
        "",
        "Objects that cannot be used, and why. They stay in `unigrasp/clouds/objects/split.json` (the split is by",
        "id) and are skipped when instances are made (`unigrasp.clouds.objects.iter_instances`). The check is",
        "generic (`unigrasp.clouds.objects.pose.mesh_defect`): empty, NaN/inf vertices, bad face indices,",
        "degenerate (flat or zero area), inside out; and (`instances.rest_pose`) too thin: lying in its stable",
        "pose at the smallest scale (5 cm) lower than 2 mm, twice the 1 mm of table points that rendering drops.",
        "",
        f"Checked {len(ids)} objects ({len(bullet_ids())} random_urdfs, {len(procedural_ids())} procedural)"
        f" in {seconds:.1f} s. Regenerate with `python -m unigrasp.clouds.objects.report`.",
        "",
        "| object | reason |",
        "| --- | --- |",
        *[f"| `{k}` | {v} |" for k, v in sorted(broken.items())],
        "",
    ]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines))
    return out, broken, seconds


def write_examples(out: Path = DOCS / "examples.png", object_ids: tuple[str, ...] = EXAMPLES) -> Path:
    """A PNG of the fused 8-view clouds (2048 points) of a few objects at 15 cm, with their normals."""
    clouds = []
    titles = []
    for object_id in object_ids:
        inst = object_instance(object_id, 2)
        cloud = inst.cloud()
        clouds.append((cloud.points, cloud.normals))
        titles.append(f"{inst.instance_id} ({100 * inst.longest_side:.0f} cm)")
    return plot_clouds(clouds, titles, out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-survey", action="store_true", help="only write the picture")
    args = parser.parse_args()
    if not args.no_survey:
        path, broken, seconds = write_skipped()
        print(f"{path}: {len(broken)} skipped, survey took {seconds:.1f} s")
    print(write_examples())


if __name__ == "__main__":
    main()
