"""The service's settings: one object, read from ``UNIGRASP_*`` environment variables, owned by the app.

The domain core reads no environment; everything it needs from here is passed in (bundle limits,
point limits, the data folder). The variables and their defaults are those of the API's "Limits".
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from unigrasp.constants import MAX_CLOUD_POINTS
from unigrasp.hands.upload.limits import BundleLimits

MiB = 1024 * 1024


def cgroup_cpu_limit(cpu_max: Path = Path("/sys/fs/cgroup/cpu.max")) -> float | None:
    """The container's CPU limit from cgroup v2 (``quota period`` in cpu.max), or None when unlimited."""
    try:
        quota, period = cpu_max.read_text().split()[:2]
    except (OSError, ValueError):
        return None
    if quota == "max":
        return None
    try:
        return max(float(quota) / float(period), 0.0)
    except (ValueError, ZeroDivisionError):
        return None


def available_cpus() -> int:
    """CPUs this process may use: its affinity mask, capped by the container's CPU limit (a pod limited to
    2 CPUs on a 64-core node gets 2), never fewer than 1."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        n = os.cpu_count() or 1
    limit = cgroup_cpu_limit()
    if limit is not None:
        n = min(n, math.ceil(limit))
    return max(1, n)


class Settings(BaseSettings):
    """Every knob of a deployment. Sizes in MB (MiB), times in seconds unless the name says otherwise."""

    model_config = SettingsConfigDict(env_prefix="UNIGRASP_", extra="ignore", frozen=True)

    max_upload_mb: float = Field(50.0, gt=0, description="largest request body of POST /v1/hands")
    max_archive_files: int = Field(500, gt=0, description="members of an uploaded archive")
    max_unpacked_mb: float = Field(200.0, gt=0, description="bytes an archive may unpack to")
    max_mesh_faces: int = Field(500_000, gt=0, description="faces (and vertices) of one mesh")
    max_points: int = Field(MAX_CLOUD_POINTS, ge=64, le=MAX_CLOUD_POINTS, description="points of one cloud")
    max_concurrency: int = Field(default_factory=available_cpus, gt=0,
                                 description="requests doing CPU work at once (default: the CPUs this process may use)")
    max_queue: int = Field(16, ge=0, description="requests waiting for a worker before 503")
    onnx_threads: int | None = Field(None, gt=0, description="intra-op threads of each ONNX Runtime session "
                                     "(default: the CPUs this process may use over max_concurrency, at least 1)")
    hand_cache: int = Field(32, gt=0, description="prepared hands kept in memory (LRU)")
    data_dir: Path = Field(Path("./unigrasp-data"), description="the SQLite store and temporary upload folders")
    redis_url: str | None = Field(None, description="share hands through this Redis instead of SQLite")
    models_dir: Path | None = Field(None, description="folder with manifest.json and the ONNX models")
    api_keys: str | None = Field(None, description="comma-separated keys; each key is a tenant")
    default_timeout_ms: int = Field(1000, gt=0, le=60_000,
                                    description="timeout_ms when a request has none (the network)")
    baseline_timeout_ms: int = Field(10_000, gt=0, le=60_000,
                                     description="timeout_ms when a baseline request has none (the paper's 10 s)")
    retry_after_s: int = Field(1, gt=0, description="Retry-After of a 503")
    warm_up: bool = Field(True, description="run one small grasp at start so compiled kernels are ready")

    @field_validator("redis_url", "api_keys")
    @classmethod
    def _blank_is_none(cls, v: str | None) -> str | None:
        return v if v and v.strip() else None

    @field_validator("models_dir", mode="before")
    @classmethod
    def _blank_dir_is_none(cls, v: object) -> object:
        return None if isinstance(v, str) and not v.strip() else v

    @property
    def keys(self) -> frozenset[str]:
        """The API keys; empty when the service is open."""
        return frozenset(k.strip() for k in (self.api_keys or "").split(",") if k.strip())

    @property
    def session_threads(self) -> int:
        """Intra-op threads of each ONNX Runtime session: ``onnx_threads``, else the CPUs this process may use
        (its affinity and the container's CPU limit) shared among the ``max_concurrency`` requests that may run
        a network at once, so that they do not run more threads than there are CPUs."""
        return self.onnx_threads or max(1, available_cpus() // self.max_concurrency)

    @property
    def alone_threads(self) -> int | None:
        """Intra-op threads of a request that runs alone: every CPU this process may use, where that is more
        than :attr:`session_threads` and ``onnx_threads`` is not set (then every graph is opened twice, and a
        lone request's network runs on all of them: 0.67-0.76x its time on two CPUs, docs/RESULTS.md
        "Service"); else None (one session per graph)."""
        cpus = available_cpus()
        return cpus if self.onnx_threads is None and cpus > self.session_threads else None

    @property
    def bundle_limits(self) -> BundleLimits:
        return BundleLimits(
            max_upload_bytes=int(self.max_upload_mb * MiB),
            max_files=self.max_archive_files,
            max_unpacked_bytes=int(self.max_unpacked_mb * MiB),
            max_mesh_faces=self.max_mesh_faces,
            max_mesh_vertices=self.max_mesh_faces,
        )

    @property
    def max_hand_body(self) -> int:
        """Bytes of a POST /v1/hands body: the upload plus room for the multipart framing and options."""
        return int(self.max_upload_mb * MiB) + 64 * 1024

    @property
    def max_grasp_body(self) -> int:
        """Bytes of a POST grasps body: generous for max_points points with normals, as JSON or a file."""
        from unigrasp.clouds.check import max_file_bytes

        return max_file_bytes(self.max_points) + 64 * 1024
