"""Settings: defaults, environment variables, and the CPU count a container really has."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from service.config import Settings, cgroup_cpu_limit


@pytest.mark.parametrize(("text", "limit"), [("max 100000", None), ("200000 100000", 2.0), ("150000 100000", 1.5),
                                             ("garbage", None)])
def test_cgroup_cpu_limit(tmp_path: Path, text: str, limit: float | None) -> None:
    f = tmp_path / "cpu.max"
    f.write_text(text + "\n")
    assert cgroup_cpu_limit(f) == limit
    assert cgroup_cpu_limit(tmp_path / "absent") is None


def test_settings_from_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("UNIGRASP_MAX_UPLOAD_MB", "3")
    monkeypatch.setenv("UNIGRASP_API_KEYS", " a , b,, ")
    monkeypatch.setenv("UNIGRASP_REDIS_URL", "")
    monkeypatch.setenv("UNIGRASP_DATA_DIR", str(tmp_path))
    s = Settings()
    assert s.bundle_limits.max_upload_bytes == 3 * 1024 * 1024
    assert s.keys == frozenset({"a", "b"}) and s.redis_url is None and s.data_dir == tmp_path
    assert s.max_concurrency >= 1
    monkeypatch.setenv("UNIGRASP_MAX_POINTS", "10")
    with pytest.raises(ValueError, match="max_points"):
        Settings()


def test_onnx_threads_share_the_cpus_among_the_requests_at_once(monkeypatch: pytest.MonkeyPatch) -> None:
    """Each ONNX Runtime session gets the CPUs over max_concurrency (at least 1), or UNIGRASP_ONNX_THREADS;
    the service's sessions are opened with it."""
    import service.config as config

    monkeypatch.setattr(config, "available_cpus", lambda: 8)
    assert Settings(max_concurrency=2).session_threads == 4
    assert Settings(max_concurrency=3).session_threads == 2
    assert Settings(max_concurrency=16).session_threads == 1
    assert Settings(max_concurrency=2).alone_threads == 8  # a lone request's sessions: every CPU
    assert Settings(max_concurrency=1).alone_threads is None  # one request at a time has them all already
    monkeypatch.setenv("UNIGRASP_ONNX_THREADS", "3")
    assert Settings(max_concurrency=2).session_threads == 3
    assert Settings(max_concurrency=2).alone_threads is None  # threads set by hand: one session per graph
    monkeypatch.setenv("UNIGRASP_ONNX_THREADS", "0")
    with pytest.raises(ValueError, match="onnx_threads"):
        Settings()


def test_the_models_are_loaded_with_the_threads_asked_for() -> None:
    from service.models import load_models

    models = Path(__file__).resolve().parents[2] / "models"
    m = load_models(models, threads=1)
    ranker = m.rankers["pssn"]
    assert m.embedder is not None
    for net in ranker.networks.values():  # type: ignore[attr-defined]
        assert net.session.get_session_options().intra_op_num_threads == 1
    assert m.embedder.session.get_session_options().intra_op_num_threads == 1  # type: ignore[attr-defined]


def test_a_lone_request_runs_the_wide_sessions_and_concurrent_ones_the_narrow() -> None:
    """With a second thread count and an ``alone`` test, every graph is opened twice; each run takes the wide
    session while alone() holds and the narrow one otherwise, and both give the same scores."""
    import numpy as np

    from service.models import load_models
    from unigrasp.inference.sessions import SessionPair

    class Spy:
        """A session that notes its name when run, then runs the real one."""

        def __init__(self, name: str, session: Any, used: list[str]) -> None:
            self.name, self.session, self.used = name, session, used

        def run(self, outputs: Any, feeds: Any) -> Any:
            self.used.append(self.name)
            return self.session.run(outputs, feeds)

    busy = {"alone": True}
    models = Path(__file__).resolve().parents[2] / "models"
    m = load_models(models, threads=1, wide_threads=2, alone=lambda: busy["alone"])
    net = m.rankers["pssn"].networks[3]  # type: ignore[attr-defined]
    pair = net.session
    assert isinstance(pair, SessionPair) and isinstance(m.embedder.session, SessionPair)  # type: ignore[union-attr]
    assert pair.narrow.get_session_options().intra_op_num_threads == 1
    assert pair.wide.get_session_options().intra_op_num_threads == 2
    used: list[str] = []
    pair.narrow, pair.wide = Spy("narrow", pair.narrow, used), Spy("wide", pair.wide, used)
    rng = np.random.default_rng(0)
    points = rng.normal(size=(512, 3)).astype(np.float32) * 0.03
    normals = points / np.linalg.norm(points, axis=1, keepdims=True)
    alone = net.run(points, np.zeros(768, dtype=np.float32), normals)
    busy["alone"] = False
    shared = net.run(points, np.zeros(768, dtype=np.float32), normals)
    assert used == ["wide", "narrow"]
    np.testing.assert_array_equal(alone[0], shared[0])
    np.testing.assert_allclose(alone[1], shared[1], atol=1e-5)
    same = load_models(models, threads=2, wide_threads=2, alone=lambda: True)  # no more threads: one session
    assert not isinstance(same.embedder.session, SessionPair)  # type: ignore[union-attr]
