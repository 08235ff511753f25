"""Caps on uploads: one dataclass that the bundle, the archive extractor and the mesh reader share."""

from __future__ import annotations

from dataclasses import dataclass

from unigrasp.errors import BundleLimitError

MiB = 1024 * 1024


@dataclass(frozen=True)
class BundleLimits:
    """Caps on uploads (API.md "Limits"). Sizes in bytes; ratio = uncompressed / compressed."""

    max_upload_bytes: int = 50 * MiB
    max_files: int = 500
    max_unpacked_bytes: int = 200 * MiB
    max_ratio: float = 100.0
    max_mesh_faces: int = 500_000
    max_mesh_vertices: int = 500_000


def check_upload_size(size: int, limits: BundleLimits) -> None:
    if size > limits.max_upload_bytes:
        raise BundleLimitError(
            f"The upload is {size / MiB:.1f} MiB, more than the {limits.max_upload_bytes / MiB:g} MiB limit."
        )
