"""Registration cost is bounded by design (issue 8): a generated high-poly hand loads within a stated
memory bound, and the bounded pad search gives the answer of the unbounded one."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from unigrasp.hands.model import pads
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.sources.highpoly import write_high_poly_hand
from unigrasp.hands.upload.meshes import nearest_surface_point

#: The stated bound (docs/design-notes.md): registering a 16-DoF hand with 20 k faces on each of its 17
#: links raises the resident set by at most this much (measured: about 150 MB; the code before this
#: bound needed ~2.7 GB at 5 k faces per link and grew with faces x finger vertices).
HIGH_POLY_PEAK_MB = 400


def _status_kb(key: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1])
    raise KeyError(key)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="peak resident set via /proc (Linux)")
def test_high_poly_hand_loads_within_the_memory_bound(tmp_path: Path) -> None:
    path = write_high_poly_hand(tmp_path, faces_per_link=20_000)
    rss0 = _status_kb("VmRSS")
    Path("/proc/self/clear_refs").write_text("5")  # reset the high-water mark
    hand = load_hand(path)
    hand.surface_samples  # noqa: B018 - part of registration
    peak_mb = (_status_kb("VmHWM") - rss0) / 1024
    assert hand.dof == 16 and hand.n_fingers == 4
    assert min(len(m.faces) for m in hand.link_meshes.values()) >= 20_000
    assert peak_mb < HIGH_POLY_PEAK_MB, f"registration peaked at {peak_mb:.0f} MB"


def test_blocked_clear_test_equals_all_pairs(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(1)
    centres = rng.uniform(-0.03, 0.03, (500, 3))
    normals = rng.normal(size=(500, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    finger = rng.uniform(-0.08, 0.08, (40, 3))
    d = finger[None] - centres[:, None]
    near = np.linalg.norm(d, axis=2) < pads.PAD_CLEAR_RADIUS_M
    out = np.einsum("fvi,fi->fv", d, normals)
    expected = ~np.any(near & (out > pads.PAD_CLEAR_TOL_M), axis=1)
    assert 0 < expected.sum() < len(expected)  # both outcomes occur
    monkeypatch.setattr(pads, "PAD_BLOCK_PAIRS", 7 * 40)  # blocks of 7 faces, the last one short
    assert np.array_equal(pads._clear_faces(centres, normals, finger), expected)


def test_pad_on_a_decimated_tip_is_on_the_raw_surface(monkeypatch: pytest.MonkeyPatch) -> None:
    """A 20 k-face tip: the pad is searched on its 4 k-face decimation, then put on the raw surface; the
    unbounded search on the raw mesh finds the same pad to a fraction of a millimetre."""
    tip = trimesh.creation.icosphere(subdivisions=5, radius=0.01)
    tip.apply_scale((1.0, 0.6, 2.0))
    assert len(tip.faces) > pads.PAD_MAX_FACES
    centre = np.array([0.04, 0.01, 0.005])
    finger = np.array([[0.0, 0.0, -0.03], [0.012, 0.0, -0.018]])
    p, n = pads._nearest_facing_point(tip, centre, finger)
    assert nearest_surface_point(tip, p)[0] == pytest.approx(p, abs=1e-12)
    monkeypatch.setattr(pads, "PAD_MAX_FACES", 10**9)
    p_raw, n_raw = pads._nearest_facing_point(tip, centre, finger)
    assert np.linalg.norm(p - p_raw) < 5e-4
    assert np.degrees(np.arccos(np.clip(n @ n_raw, -1, 1))) < 5.0


def test_nearest_surface_point_matches_trimesh() -> None:
    mesh = trimesh.creation.capsule(radius=0.02, height=0.05, count=[24, 24])
    rng = np.random.default_rng(2)
    for q in rng.normal(scale=0.05, size=(100, 3)):
        ours, face = nearest_surface_point(mesh, q)
        ref, dist, _ = trimesh.proximity.closest_point(mesh, q[None])
        assert np.linalg.norm(ours - q) == pytest.approx(dist[0], abs=1e-12)
        assert np.linalg.norm(ours - ref[0]) < 1e-9
        assert trimesh.triangles.closest_point(mesh.triangles[[face]], q[None])[0] == pytest.approx(ours)
