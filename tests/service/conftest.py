"""Fixtures of the service tests: real uvicorn processes, real Redis, real hands and rendered objects."""

from __future__ import annotations

import io
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import trimesh
from servers import Redis, Server

from unigrasp.client import UniGraspClient
from unigrasp.clouds.render import render_cloud
from unigrasp.hands.model.export import export_options, export_zip
from unigrasp.hands.sources.catalog import load_catalog_hand
from unigrasp.hands.sources.heldout import held_out_zip
from unigrasp.hands.sources.procedural import generate_grippers

TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)


@dataclass
class Upload:
    """A hand as a user uploads it, and the URDF an independent checker reads."""

    name: str
    data: bytes
    filename: str
    options: dict[str, Any]


def _procedural(index: int) -> tuple[str, str]:
    return next((n, u) for i, (n, u) in enumerate(generate_grippers(index + 1, seed=0)) if i == index)


def _zip(files: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in files.items():
            z.writestr(name, data)
    return buf.getvalue()


@pytest.fixture(scope="session")
def uploads() -> dict[str, Upload]:
    """Procedural hands (one as a single URDF, one zipped in a folder), catalog hands (exported bundles) and a
    held-out hand (its vendor files)."""
    out = {}
    name, urdf = _procedural(6)  # 2 prismatic jaws
    out["proc-2f"] = Upload("proc-2f", urdf.encode(), f"{name}.urdf", {})
    name, urdf = _procedural(1)  # 3 prismatic fingers
    out["proc-3f"] = Upload("proc-3f", _zip({f"gripper/{name}.urdf": urdf.encode()}), f"{name}.zip", {})
    for cat in ("panda-hand", "allegro-3f", "allegro"):
        hand = load_catalog_hand(cat)
        out[cat] = Upload(cat, export_zip(hand), f"{cat}.zip", export_options(hand))
    # a held-out real hand as a user uploads it: the vendor's own MJCF and meshes zipped, no options
    out["inspire-hand"] = Upload("inspire-hand", held_out_zip("inspire-hand"), "inspire-hand.zip", {})
    return out


@dataclass
class Obj:
    name: str
    points: np.ndarray
    normals: np.ndarray


@pytest.fixture(scope="session")
def objects() -> dict[str, Obj]:
    """Clouds rendered from 8 views of objects on a table (z = 0), with their mesh normals."""
    box = trimesh.creation.box(extents=(0.05, 0.04, 0.08))
    cyl = trimesh.creation.cylinder(radius=0.03, height=0.10, sections=48)
    out = {}
    for name, mesh in (("box", box), ("cylinder", cyl)):
        mesh = mesh.copy()
        mesh.apply_translation([0.3, -0.1, -mesh.bounds[0, 2]])  # off the origin: poses must follow the cloud
        c = render_cloud(mesh, 2048, seed=0)
        out[name] = Obj(name, c.points, c.normals)
    return out


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    d = tmp_path_factory.mktemp("server")
    s = Server({"UNIGRASP_DATA_DIR": str(d / "data")}, d / "server.log")
    yield s
    s.stop()


@pytest.fixture(scope="module")
def client(server: Server) -> Iterator[UniGraspClient]:
    with UniGraspClient(server.url) as c:
        yield c


@pytest.fixture(scope="module")
def redis_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Redis]:
    r = Redis(tmp_path_factory.mktemp("redis"))
    yield r
    r.stop()


def unpack_to(upload: Upload, folder: Path) -> Path:
    from checks import unpack

    return unpack(upload.data, upload.filename, folder)
