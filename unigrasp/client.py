"""A typed Python client for the UniGrasp HTTP API (httpx).

    from unigrasp.client import UniGraspClient
    with UniGraspClient("http://127.0.0.1:8000") as c:
        hand = c.register_hand("panda.zip", options={"fingers": ["panda_leftfinger", "panda_rightfinger"]})
        result = c.grasps(hand["id"], points, top_k=5, support_plane=([0, 0, 1], 0.0))
        for g in result["grasps"]:
            print(g["rank"], g["hand_pose"], g["joint_positions"])

Responses are the API's JSON objects, typed as :class:`typing.TypedDict`; every error response raises
:class:`APIError` carrying the problem (status, title, detail). Needs ``httpx`` (``pip install
'unigrasp[client]'``).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Literal, TypedDict

import numpy as np


class Finger(TypedDict):
    name: str
    tip_link: str
    joints: list[str]


class Mimic(TypedDict):
    joint: str
    multiplier: float
    offset: float


class Joint(TypedDict):
    name: str
    type: str
    lower: float
    upper: float
    mimic: Mimic | None


class Embedding(TypedDict):
    dim: int
    configurations: int
    ms: float


class Hand(TypedDict):
    id: str
    name: str
    format: str
    dof: int
    n_fingers: int
    fingers: list[Finger]
    joints: list[Joint]
    embedding: Embedding | None
    warnings: list[str]
    created_at: str


class Contact(TypedDict):
    finger: str
    index: int
    point: list[float]
    normal: list[float]
    pad_offset: list[float] | None


class Pose(TypedDict):
    position: list[float]
    orientation: list[float]


class Grasp(TypedDict):
    rank: int
    score: float
    quality: float
    contacts: list[Contact]
    hand_pose: Pose | None
    joint_positions: dict[str, float] | None
    approach: list[float] | None
    ik_error_mm: float | None


class Stats(TypedDict):
    candidates: int
    force_closure: int
    ik_solved: int
    collision_free: int
    timed_out: bool


class GraspResponse(TypedDict):
    hand_id: str
    model: dict[str, str]
    grasps: list[Grasp]
    candidates_evaluated: int
    stats: Stats
    timing_ms: dict[str, float]


class APIError(Exception):
    """An error response: ``status`` and the problem+json body (``detail`` says what to fix)."""

    def __init__(self, status: int, problem: dict[str, Any], headers: dict[str, str] | None = None) -> None:
        self.status = status
        self.problem = problem
        self.headers = headers or {}
        super().__init__(f"{status} {problem.get('title', '')}: {problem.get('detail', problem)}")

    @property
    def detail(self) -> str:
        return str(self.problem.get("detail", ""))


def _httpx() -> Any:
    try:
        import httpx
    except ImportError as e:  # pragma: no cover - depends on the install
        raise ImportError("unigrasp.client needs httpx: pip install 'unigrasp[client]'") from e
    return httpx


class UniGraspClient:
    """A session with one UniGrasp server. ``api_key`` defaults to ``$UNIGRASP_API_KEY``."""

    def __init__(self, base_url: str, api_key: str | None = None, timeout: float = 120.0) -> None:
        httpx = _httpx()
        key = api_key if api_key is not None else os.environ.get("UNIGRASP_API_KEY")
        headers = {"Authorization": f"Bearer {key}"} if key else {}
        self.http = httpx.Client(base_url=base_url, headers=headers, timeout=timeout)

    def __enter__(self) -> UniGraspClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.http.close()

    # ---------------------------------------------------------------- plumbing
    def _check(self, r: Any) -> Any:
        if r.status_code >= 400:
            try:
                problem = r.json()
            except ValueError:
                problem = {"title": r.reason_phrase, "detail": r.text[:500]}
            raise APIError(r.status_code, problem, dict(r.headers))
        return r

    # ---------------------------------------------------------------- hands
    def register_hand(self, file: str | os.PathLike[str] | bytes, *, filename: str | None = None,
                      options: dict[str, Any] | None = None) -> Hand:
        """POST /v1/hands with a .urdf / .xml file or a .zip / .tar.gz bundle (a path, or bytes + filename)."""
        hand, _ = self.register_hand_status(file, filename=filename, options=options)
        return hand

    def register_hand_status(self, file: str | os.PathLike[str] | bytes, *, filename: str | None = None,
                             options: dict[str, Any] | None = None) -> tuple[Hand, int]:
        """Like :meth:`register_hand`, also returning the status: 201 new, 200 registered before."""
        if isinstance(file, bytes | bytearray):
            data, name = bytes(file), filename or "hand.urdf"
        else:
            data, name = Path(file).read_bytes(), filename or Path(file).name
        form = {"options": json.dumps(options)} if options else None
        r = self._check(self.http.post("/v1/hands", files={"file": (name, data)}, data=form))
        hand: Hand = r.json()
        return hand, int(r.status_code)

    def hands(self) -> list[Hand]:
        hands: list[Hand] = self._check(self.http.get("/v1/hands")).json()["hands"]
        return hands

    def hand(self, hand_id: str) -> Hand:
        hand: Hand = self._check(self.http.get(f"/v1/hands/{hand_id}")).json()
        return hand

    def delete_hand(self, hand_id: str) -> None:
        self._check(self.http.delete(f"/v1/hands/{hand_id}"))

    # ---------------------------------------------------------------- grasps
    @staticmethod
    def _params(top_k: int, method: Literal["pssn", "baseline"] | None, ik: bool, timeout_ms: int | None,
                support_plane: tuple[Any, float] | None, seed: int) -> dict[str, Any]:
        params: dict[str, Any] = {"top_k": top_k, "ik": ik, "seed": seed}
        if method is not None:
            params["method"] = method
        if timeout_ms is not None:
            params["timeout_ms"] = timeout_ms
        if support_plane is not None:
            params["support_plane"] = {"normal": [float(v) for v in support_plane[0]],
                                       "offset": float(support_plane[1])}
        return params

    def grasps(self, hand_id: str, points: Any, normals: Any | None = None, *, top_k: int = 10,
               method: Literal["pssn", "baseline"] | None = None, ik: bool = True, timeout_ms: int | None = None,
               support_plane: tuple[Any, float] | None = None, seed: int = 0) -> GraspResponse:
        """POST /v1/hands/{id}/grasps with the cloud as JSON. points, normals : (N, 3) metres / outward."""
        body = self._params(top_k, method, ik, timeout_ms, support_plane, seed)
        body["points"] = np.asarray(points, dtype=float).tolist()
        if normals is not None:
            body["normals"] = np.asarray(normals, dtype=float).tolist()
        out: GraspResponse = self._check(self.http.post(f"/v1/hands/{hand_id}/grasps", json=body)).json()
        return out

    def grasps_file(self, hand_id: str, cloud: str | os.PathLike[str], *, top_k: int = 10,
                    method: Literal["pssn", "baseline"] | None = None, ik: bool = True, timeout_ms: int | None = None,
                    support_plane: tuple[Any, float] | None = None, seed: int = 0) -> GraspResponse:
        """POST /v1/hands/{id}/grasps with a cloud file (.ply, .pcd, .npy, .xyz)."""
        params = self._params(top_k, method, ik, timeout_ms, support_plane, seed)
        path = Path(cloud)
        r = self.http.post(f"/v1/hands/{hand_id}/grasps", files={"cloud": (path.name, path.read_bytes())},
                           data={"params": json.dumps(params)})
        out: GraspResponse = self._check(r).json()
        return out

    # ---------------------------------------------------------------- service
    def health(self) -> dict[str, Any]:
        out: dict[str, Any] = self._check(self.http.get("/healthz")).json()
        return out

    def ready(self) -> dict[str, Any]:
        out: dict[str, Any] = self._check(self.http.get("/readyz")).json()
        return out

    def models(self) -> dict[str, Any]:
        out: dict[str, Any] = self._check(self.http.get("/v1/models")).json()
        return out

    def metrics(self) -> str:
        text: str = self._check(self.http.get("/metrics")).text
        return text
