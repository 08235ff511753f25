"""The deployment files under docker/, read for the tests: the Dockerfile's instructions, the YAML documents,
the app's routes and the settings' environment variable names."""

from __future__ import annotations

import json
import math
import re
from functools import cache
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[2]
DOCKER = ROOT / "docker"
K8S = DOCKER / "k8s"
PREFIX = "UNIGRASP_"


def dockerfile() -> list[tuple[str, str]]:
    """(INSTRUCTION, arguments) in order, continuation lines joined, comments dropped."""
    out: list[tuple[str, str]] = []
    pending = ""
    for raw in (DOCKER / "Dockerfile").read_text().splitlines():
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        line = pending + line
        pending = ""
        word, _, rest = line.partition(" ")
        out.append((word.upper(), rest.strip()))
    return out


def stages() -> list[list[tuple[str, str]]]:
    """The Dockerfile's instructions cut at each FROM (the ARGs before the first FROM are stage 0)."""
    out: list[list[tuple[str, str]]] = [[]]
    for ins in dockerfile():
        if ins[0] == "FROM":
            out.append([])
        out[-1].append(ins)
    return out


def env_of(instructions: list[tuple[str, str]]) -> dict[str, str]:
    """The ENV key=value pairs of these instructions."""
    env: dict[str, str] = {}
    for word, rest in instructions:
        if word == "ENV":
            for m in re.finditer(r"(\w+)=(\S+)", rest):
                env[m.group(1)] = m.group(2)
    return env


def exec_form(args: str) -> list[str]:
    """A JSON array argument (exec form), or an AssertionError."""
    value = json.loads(args)
    assert isinstance(value, list) and all(isinstance(v, str) for v in value), args
    return value


def healthcheck() -> tuple[dict[str, str], list[str]]:
    """The HEALTHCHECK's options and its exec-form command (after CMD)."""
    [rest] = [r for w, r in dockerfile() if w == "HEALTHCHECK"]
    opts = dict(re.findall(r"--([\w-]+)=(\S+)", rest))
    cmd = rest[rest.index("CMD") + 3:].strip()
    return opts, exec_form(cmd)


def yaml_docs(path: Path) -> list[dict[str, Any]]:
    with path.open() as f:
        return [d for d in yaml.safe_load_all(f) if d is not None]


def k8s_objects() -> dict[str, dict[str, Any]]:
    """Every object under docker/k8s/ but the kustomization, by kind (one of each)."""
    objs: dict[str, dict[str, Any]] = {}
    for path in sorted(K8S.glob("*.yaml")):
        for doc in yaml_docs(path):
            if doc.get("kind") == "Kustomization":
                continue
            assert doc["kind"] not in objs, f"two {doc['kind']} objects"
            objs[doc["kind"]] = doc
    return objs


def compose() -> dict[str, Any]:
    [doc] = yaml_docs(DOCKER / "compose.yaml")
    return doc


@cache
def _app() -> Any:
    from service.app import create_app

    return create_app()


def serves(path: str, method: str = "GET") -> bool:
    """Whether the app has a route that fully matches this request (asked of its own routes, so included
    routers count however this FastAPI version represents them)."""
    from starlette.routing import Match

    scope = {"type": "http", "path": path, "method": method, "root_path": "", "path_params": {}}
    return any(r.matches(scope)[0] == Match.FULL for r in _app().routes)


def _paths(routes: Any, prefix: str = "") -> set[str]:
    out: set[str] = set()
    for r in routes:
        if hasattr(r, "original_router"):  # FastAPI >= 0.16x: an included router kept as one entry
            out |= _paths(r.original_router.routes, prefix + getattr(r.include_context, "prefix", ""))
        elif hasattr(r, "path"):
            out.add(prefix + r.path)
    return out


@cache
def routes() -> frozenset[str]:
    """The paths of the app's routes, read from the app itself (probe paths must also pass serves())."""
    return frozenset(_paths(_app().routes))


@cache
def setting_names() -> frozenset[str]:
    """The UNIGRASP_* variables the service reads (one per Settings field)."""
    from service.config import Settings

    return frozenset(PREFIX + name.upper() for name in Settings.model_fields)


def cpu_quantity(q: str | int | float) -> float:
    """A Kubernetes CPU quantity in CPUs ("2", "1500m", 2)."""
    s = str(q)
    return int(s[:-1]) / 1000 if s.endswith("m") else float(s)


def ceil_cpus(q: str | int | float) -> int:
    """What a resourceFieldRef with divisor 1 gives for this CPU quantity (rounded up)."""
    return math.ceil(cpu_quantity(q))
