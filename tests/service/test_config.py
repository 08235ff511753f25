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
