"""The build driver: plan the units, skip finished shards, run the rest on Ray (or serially), record the run.

Units: one per object instance (cloud, normals, force-closure sets) and one per (instance, group of
``hands_per_unit`` hands), which waits for its instance. A unit takes seconds, so a lost worker costs
little; Ray retries a failed task, and a unit that still fails is reported and left for the next run.
Ray runs locally on all cores by default, or joins a cluster at ``address`` (the output folder must
then be shared by the nodes). Two builds must not write to one folder at once (a lock file says so).
"""

from __future__ import annotations

import json
import logging
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from training.data.config import DatasetConfig
from training.data.generate import InstanceUnit, PairUnit, instance_key, pair_key, run_instance, run_pairs
from training.data.hands import procedural_fingers, procedural_names
from training.data.shards import shard_problem, stale_temporaries

log = logging.getLogger(__name__)

MANIFEST = "build.json"
LOCK = ".build.lock"
_THREADS = {v: "1" for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}


def _evenly(ids: list[str], n: int | None, phase: int = 0) -> list[str]:
    """``n`` evenly spaced ids (None = all), each moved ``phase`` places on (wrapping): while ``phase`` is under
    half the spacing, the ids of two phases are disjoint."""
    if n is None or n >= len(ids):
        return list(ids)
    return [ids[(int(i) + phase) % len(ids)] for i in np.linspace(0, len(ids) - 1, n).round()]


def plan(cfg: DatasetConfig) -> tuple[list[InstanceUnit], list[PairUnit]]:
    """Every unit of the config, instances in split order, each followed (in ``pairs``) by its hand groups."""
    from unigrasp.clouds.objects.split import load_split

    out = Path(cfg.out)
    procedural = procedural_names(cfg.procedural_count, cfg.procedural_stream)
    if cfg.procedural_fingers is not None:
        procedural = [p for p in procedural if procedural_fingers(p) in cfg.procedural_fingers]
    m = len(procedural) if cfg.procedural_per_instance is None else min(cfg.procedural_per_instance, len(procedural))
    instances: list[InstanceUnit] = []
    pairs: list[PairUnit] = []
    for split, n in (("train", cfg.train_objects), ("test", cfg.test_objects)):
        if n == 0:
            continue
        objects = _evenly(load_split(split), n, cfg.object_phase)  # type: ignore[arg-type]
        for j, (object_id, s) in enumerate((o, s) for o in objects for s in cfg.scales):
            unit = InstanceUnit(split, object_id, s, str(out / "instances" / split / f"{object_id}@{s}.h5"))
            instances.append(unit)
            if split == "train":
                hands = list(cfg.train_hands) + [procedural[(j * m + t) % len(procedural)] for t in range(m)]
            else:
                hands = (list(cfg.train_hands) if cfg.test_with_train_hands else []) + list(cfg.held_out_hands)
            for g in range(0, len(hands), cfg.hands_per_unit):
                group = tuple(hands[g:g + cfg.hands_per_unit])
                path = out / "pairs" / split / unit.instance_id / f"g{g // cfg.hands_per_unit:03d}.h5"
                pairs.append(PairUnit(split, unit.instance_id, f"g{g // cfg.hands_per_unit:03d}", group, str(path),
                                      unit.path))
    return instances, pairs


@dataclass
class BuildReport:
    units: int
    done_before: int = 0
    computed: int = 0
    failed: list[tuple[str, str]] = field(default_factory=list)
    n_checked: int = 0
    wall_s: float = 0.0
    workers: str = "serial"
    stopped_early: bool = False
    redone: dict[str, str] = field(default_factory=dict)


class _Lock:
    def __init__(self, folder: Path) -> None:
        self.path = folder / LOCK

    def __enter__(self) -> _Lock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists():
            try:
                pid = int(self.path.read_text().strip() or 0)
                os.kill(pid, 0)
            except (ValueError, ProcessLookupError, PermissionError):
                self.path.unlink()  # left by a build that died
            else:
                raise RuntimeError(f"another build (pid {pid}) is writing {self.path.parent}; remove {self.path} "
                                   "if it is gone")
        fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        os.write(fd, str(os.getpid()).encode())
        os.close(fd)
        return self

    def __exit__(self, *exc: object) -> None:
        self.path.unlink(missing_ok=True)


def _todo(cfg: DatasetConfig, report: BuildReport) -> list[tuple[InstanceUnit | None, InstanceUnit, list[PairUnit]]]:
    """Per instance: (the instance unit if it must run, the unit, its pair units that must run)."""
    instances, pairs = plan(cfg)
    by_instance: dict[str, list[PairUnit]] = {}
    for p in pairs:
        by_instance.setdefault(p.instance_path, []).append(p)
    ikey, pkey = instance_key(cfg), pair_key(cfg)
    todo = []
    for u in instances:
        why = shard_problem(Path(u.path), "instance", ikey, {"instance_id": u.instance_id})
        if why not in (None, "missing"):
            report.redone[u.path] = why
        need = []
        for p in by_instance.get(u.path, []):
            pwhy = shard_problem(Path(p.path), "pair", pkey, {"instance_id": p.instance_id, "hands": list(p.hands)})
            if pwhy not in (None, "missing"):
                report.redone[p.path] = pwhy
            if pwhy is not None:
                need.append(p)
        report.done_before += (why is None) + len(by_instance.get(u.path, [])) - len(need)
        if why is not None or need:
            todo.append((u if why is not None else None, u, need))
    return todo


def _serial(cfg: DatasetConfig, todo: list[Any], bar: tqdm, report: BuildReport, limit: int | None) -> None:
    """Run the units in this process, with one BLAS thread like the Ray workers (``_THREADS``): a matrix
    product split over two threads may round differently, and serial and Ray shards must be equal bit for bit."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        _serial_units(cfg, todo, bar, report, limit)


def _serial_units(cfg: DatasetConfig, todo: list[Any], bar: tqdm, report: BuildReport, limit: int | None) -> None:
    for first, _u, pairs in todo:
        for unit, fn in [(first, run_instance)] * (first is not None) + [(p, run_pairs) for p in pairs]:
            if limit is not None and report.computed + len(report.failed) >= limit:
                report.stopped_early = True
                return
            try:
                res = fn(cfg, unit)
            except Exception as e:
                log.exception("unit %s failed", unit.path)
                report.failed.append((unit.path, f"{type(e).__name__}: {e}"))
            else:
                report.computed += 1
                report.n_checked += res.get("n_checked", 0)
            bar.update(1)
            bar.set_postfix(sets_s=f"{report.n_checked / max(bar.format_dict['elapsed'], 1e-9):.0f}")


def _pair_after_instance(cfg: DatasetConfig, unit: PairUnit, _instance_done: object) -> dict[str, Any]:
    return run_pairs(cfg, unit)


def _ray(cfg: DatasetConfig, todo: list[Any], bar: tqdm, report: BuildReport, limit: int | None) -> None:
    import ray

    started = not ray.is_initialized()
    if started:
        kwargs: dict[str, Any] = {"runtime_env": {"env_vars": _THREADS}, "include_dashboard": False,
                                  "log_to_driver": False}
        if cfg.address:
            ray.init(address=cfg.address, **kwargs)
        else:
            ray.init(num_cpus=cfg.workers, **kwargs)
    cpus = int(ray.cluster_resources().get("CPU", 1))
    report.workers = f"ray {cfg.address or 'local'}, {cpus} CPUs"
    inst_task = ray.remote(num_cpus=1, max_retries=2)(run_instance)
    pair_task = ray.remote(num_cpus=1, max_retries=2)(_pair_after_instance)
    window = max(16, 4 * cpus)  # tasks in flight: enough to keep every CPU busy, few enough to plan lazily

    def submit() -> Iterator[tuple[Any, str]]:
        for first, _u, pairs in todo:
            dep = inst_task.remote(cfg, first) if first is not None else None
            if first is not None:
                yield dep, first.path
            for p in pairs:
                yield pair_task.remote(cfg, p, dep), p.path

    source = submit()
    flight: dict[Any, str] = {}
    exhausted = False
    try:
        while True:
            while not exhausted and len(flight) < window and (
                    limit is None or report.computed + len(report.failed) + len(flight) < limit):
                nxt = next(source, None)
                if nxt is None:
                    exhausted = True
                    break
                flight[nxt[0]] = nxt[1]
            if not flight:
                report.stopped_early = not exhausted
                break
            ready, _ = ray.wait(list(flight), num_returns=1)
            for ref in ready:
                path = flight.pop(ref)
                try:
                    res = ray.get(ref)
                except Exception as e:
                    log.error("unit %s failed: %s", path, e)
                    report.failed.append((path, f"{type(e).__name__}: {str(e).splitlines()[-1] if str(e) else ''}"))
                else:
                    report.computed += 1
                    report.n_checked += res.get("n_checked", 0)
                bar.update(1)
                bar.set_postfix(sets_s=f"{report.n_checked / max(bar.format_dict['elapsed'], 1e-9):.0f}")
    finally:
        for ref in flight:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def _ray_available() -> bool:
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


def build(cfg: DatasetConfig, *, limit: int | None = None, progress: bool = True,
          on_report: Callable[[BuildReport], None] | None = None) -> BuildReport:
    """Build (or resume) the dataset of ``cfg`` under ``cfg.out``; ``limit`` stops after that many units.

    ``cfg.workers == 0`` (or no Ray installed) runs serially in this process.
    """
    out = Path(cfg.out)
    t0 = time.perf_counter()
    with _Lock(out):
        for tmp in stale_temporaries(out):  # left by an interrupted write; safe under the lock
            tmp.unlink()
        report = BuildReport(units=0)
        todo = _todo(cfg, report)
        n_todo = sum((first is not None) + len(p) for first, _, p in todo)
        report.units = report.done_before + n_todo
        (out / "config.json").write_text(json.dumps(asdict(cfg), indent=1) + "\n")
        total = n_todo if limit is None else min(limit, n_todo)
        with tqdm(total=total, desc=f"dataset {cfg.name}", unit="unit", disable=not progress, smoothing=0.05) as bar:
            if not n_todo:
                pass
            elif cfg.workers == 0 or not _ray_available():
                if cfg.workers != 0:
                    log.warning("ray is not installed (pip install 'unigrasp[dist]'): building serially")
                _serial(cfg, todo, bar, report, limit)
            else:
                _ray(cfg, todo, bar, report, limit)
        report.wall_s = time.perf_counter() - t0
        _record(out, cfg, report)
    if on_report is not None:
        on_report(report)
    return report


def _record(out: Path, cfg: DatasetConfig, report: BuildReport) -> None:
    """Append this run to ``build.json`` (the card sums the runs' wall times)."""
    path = out / MANIFEST
    doc = json.loads(path.read_text()) if path.is_file() else {"runs": []}
    doc["config"] = asdict(cfg)
    doc["runs"].append({
        "finished": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"), "wall_s": round(report.wall_s, 2),
        "workers": report.workers, "cpus_visible": len(os.sched_getaffinity(0)), "units": report.units,
        "done_before": report.done_before, "computed": report.computed, "failed": len(report.failed),
        "n_checked": report.n_checked, "stopped_early": report.stopped_early, "redone": len(report.redone),
    })
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(doc, indent=1) + "\n")
    os.replace(tmp, path)
