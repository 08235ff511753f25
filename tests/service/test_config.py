"""Settings: defaults, environment variables, and the CPU count a container really has."""

from __future__ import annotations

from pathlib import Path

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
    monkeypatch.setenv("UNIGRASP_ONNX_THREADS", "3")
    assert Settings(max_concurrency=2).session_threads == 3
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
