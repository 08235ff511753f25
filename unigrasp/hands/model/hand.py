"""The hand model: kinematics, contact fingers and their tip frames, configurations, surface clouds.

A :class:`Hand` is built by :func:`unigrasp.hands.model.loader.load_hand`; everything here is derived
once and then evaluated in batch.

Frames: every point and pose is in the hand root link frame, in metres.
Contact frame of a finger: a point ``offset`` on its tip link's surface and a unit ``normal``
pointing out of the finger pad, towards the object it touches (both in the tip link frame).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import trimesh

from unigrasp.clouds.fps import farthest_point_sample
from unigrasp.constants import HAND_SEED, MAX_BOUNDARY_CONFIGS, N_POINTS
from unigrasp.hands.model.kinematics import KinematicTree

#: Surface samples drawn once per hand (area weighted over all links) before FPS to N_POINTS.
N_SURFACE_SAMPLES = 4096


@dataclass(frozen=True)
class Finger:
    """A contact finger: the movable joints from the palm to its tip link, in order."""

    name: str
    tip_link: str
    joints: tuple[str, ...]


@dataclass(frozen=True)
class JointInfo:
    name: str
    type: str  # revolute, continuous, prismatic
    lower: float
    upper: float
    mimic: tuple[str, float, float] | None  # (leader, multiplier, offset)


@dataclass
class Hand:
    """A loaded hand.

    Attributes:
        name, format : display name and the input format ("urdf" or "mjcf").
        tree : compiled kinematics (independent joints ``tree.independent``, d = ``dof``).
        fingers : the contact fingers in contact order.
        tip_links : (k,) link indices of the fingers' tips.
        tip_offsets, tip_normals : (k, 3) contact point and unit pad normal in each tip link frame.
        link_meshes : link name -> mesh in the link frame (collision geometry, else visual).
        joints : every movable joint with its limits and mimic coupling.
        palm_link : the root link (the hand frame).
        urdf : the URDF tree the loader built (after the cut, drops and locks; for MJCF, MuJoCo's compiled
            body tree), geometry as in the source; :func:`unigrasp.hands.model.export.export_hand` writes it out.
        info : facts for users, e.g. ``info["warnings"]``: list of str, what the loader fixed or ignored.
    """

    name: str
    format: str
    tree: KinematicTree
    fingers: list[Finger]
    tip_links: np.ndarray
    tip_offsets: np.ndarray
    tip_normals: np.ndarray
    link_meshes: dict[str, trimesh.Trimesh]
    joints: list[JointInfo]
    palm_link: str = ""
    info: dict[str, object] = field(default_factory=dict)
    urdf: str = ""

    # ---------------------------------------------------------------- sizes
    @property
    def dof(self) -> int:
        """Number of independent joints."""
        return self.tree.dof

    @property
    def n_fingers(self) -> int:
        return len(self.fingers)

    @property
    def joint_names(self) -> list[str]:
        """Every movable joint (mimic followers included), in kinematic order."""
        return list(self.tree.joint_names)

    @property
    def lower(self) -> np.ndarray:
        return self.tree.lower

    @property
    def upper(self) -> np.ndarray:
        return self.tree.upper

    # ---------------------------------------------------------------- configurations
    @property
    def central(self) -> np.ndarray:
        """(d,) the middle of every independent joint's limits."""
        return 0.5 * (self.tree.lower + self.tree.upper)

    @cached_property
    def corner_bits(self) -> np.ndarray:
        """(c, d) bool, True = upper limit: all 2^d corners, or a fixed seeded sample of 64 of them.

        The sample always holds all-lower and all-upper.
        """
        d = self.dof
        if d == 0:
            return np.zeros((1, 0), dtype=bool)
        if 2**d <= MAX_BOUNDARY_CONFIGS:
            return ((np.arange(2**d)[:, None] >> np.arange(d)[None, :]) & 1).astype(bool)
        rng = np.random.default_rng(HAND_SEED)
        bits = [np.zeros(d, dtype=bool), np.ones(d, dtype=bool)]
        seen = {b.tobytes() for b in bits}
        while len(bits) < MAX_BOUNDARY_CONFIGS:
            for row in rng.integers(0, 2, size=(MAX_BOUNDARY_CONFIGS, d)).astype(bool):
                if row.tobytes() not in seen and len(bits) < MAX_BOUNDARY_CONFIGS:
                    seen.add(row.tobytes())
                    bits.append(row)
        return np.stack(bits)

    def configurations(self) -> np.ndarray:
        """(C, d) the central configuration first, then the boundary corners; 3 <= C <= 65 for d >= 1."""
        corners = np.where(self.corner_bits, self.tree.upper, self.tree.lower)
        return np.vstack([self.central[None], corners])

    @cached_property
    def free_joints(self) -> np.ndarray:
        """(d,) bool: independent joints that move no contact finger's tip (the fingers not named, on a
        5-finger hand given 3 fingers). IK leaves them at :attr:`held_away`."""
        tips = self.tree.link_joint[self.tip_links]
        drives_tip = np.zeros(self.dof, dtype=bool)
        for j in tips[tips >= 0]:
            chain = self.tree.ancestors(int(j))  # (n,) tree joints from the root to the tip's joint
            drives_tip |= np.abs(self.tree.A[chain]).sum(0) > 0
        return ~drives_tip

    @cached_property
    def held_away(self) -> np.ndarray:
        """(d,) the configuration the free joints are held at: each, root to tip, at the limit (lower or
        upper) that puts the links it moves farther on average from the contacts' centroid at the central
        configuration, so a finger that does not touch stays out of the object's way. The contact
        fingers' joints are central (they are solved, not held). A free joint that moves no surface sample
        is held at its lower limit."""
        x = self.central.copy()
        free = np.flatnonzero(self.free_joints)
        if not len(free):
            return x
        centre = self.tip_frames(self.central)[0][0].mean(0)
        pts, link = self.surface_samples
        # (links, n): which tree joints move each link (one row per link, not per sample)
        anc = np.stack([self.tree.ancestors(int(lj)) for lj in self.tree.link_joint])
        for j in free:  # root to tip, each given the earlier ones' choice (a few joints, not candidates)
            moved = anc[link][:, np.abs(self.tree.A[:, j]) > 0].any(1)  # samples on links j moves
            if not moved.any():  # it moves no surface (a marker's joint): nothing to hold away, the lower limit
                x[j] = self.lower[j]
                continue
            trials = np.repeat(x[None], 2, axis=0)
            trials[:, j] = self.lower[j], self.upper[j]
            R, p = self.tree.link_poses(trials)
            world = np.einsum("bsij,sj->bsi", R[:, link[moved]], pts[moved]) + p[:, link[moved]]
            far = np.linalg.norm(world - centre, axis=-1).mean(1)
            x[j] = self.upper[j] if far[1] > far[0] else self.lower[j]
        return x

    def clip(self, x: np.ndarray) -> np.ndarray:
        """Clip (B, d) independent values to the joint limits."""
        return np.clip(x, self.tree.lower, self.tree.upper)

    def joint_positions(self, x: np.ndarray) -> dict[str, float]:
        """(d,) independent values -> value of every movable joint by name (mimic joints included)."""
        q = self.tree.full_q(np.atleast_2d(x))[0]
        return {n: float(v) for n, v in zip(self.tree.joint_names, q, strict=True)}

    # ---------------------------------------------------------------- kinematics
    def link_poses(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x : (B, d) -> R : (B, m, 3, 3), p : (B, m, 3) of every link."""
        return self.tree.link_poses(np.atleast_2d(x))

    def tip_frames(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Contact points and pad normals of the fingers. x : (B, d) -> p, n : (B, k, 3)."""
        R, p = self.tree.link_poses(np.atleast_2d(x), self.tip_links)
        pts = p + np.einsum("bkij,kj->bki", R, self.tip_offsets)
        nrm = np.einsum("bkij,kj->bki", R, self.tip_normals)
        return pts, nrm

    def tip_jacobians(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Contact points (B, k, 3), pad normals (B, k, 3) and Jacobians (B, k, 6, d) of the fingers."""
        p, R, J = self.tree.point_jacobians(np.atleast_2d(x), self.tip_links, self.tip_offsets)
        nrm = np.einsum("bkij,kj->bki", R, self.tip_normals)
        return p, nrm, J

    @cached_property
    def distal_offsets(self) -> np.ndarray:
        """(k, 3) each finger's distal pad point in its tip link frame
        (:func:`unigrasp.hands.model.pads.distal_pad_offsets`): on the face its contact offset lies on (found
        or given), as far towards the fingertip's end as that face goes flat; the contact offset itself
        for a finger whose pad does not extend that way."""
        from unigrasp.hands.model.pads import distal_pad_offsets

        tips = [self.tree.link_names[int(i)] for i in self.tip_links]
        out = distal_pad_offsets(self.tree, self.link_meshes, tips, self.tip_offsets, self.tip_normals, self.central)
        out.flags.writeable = False
        return out

    @cached_property
    def rolled_frames(self) -> tuple[np.ndarray, np.ndarray]:
        """(k, 3) offsets and (k, 3) normals, in the tip link frames: where each finger's tip touches with its
        pad normal turned towards the fingertip's end (:func:`unigrasp.hands.model.pads.rolled_pad_frames`);
        the contact offset and pad normal themselves for a finger whose tip is flat there."""
        from unigrasp.hands.model.pads import rolled_pad_frames

        tips = [self.tree.link_names[int(i)] for i in self.tip_links]
        p, n = rolled_pad_frames(self.tree, self.link_meshes, tips, self.tip_offsets, self.tip_normals, self.central)
        p.flags.writeable = False
        n.flags.writeable = False
        return p, n

    @cached_property
    def approach(self) -> np.ndarray:
        """(3,) unit direction in the root frame along which the hand moves in to close: from the root
        origin to the centroid of the contact points at the central configuration."""
        p, _ = self.tip_frames(self.central)
        a = p[0].mean(0)
        if np.linalg.norm(a) < 1e-9:  # tips centred on the root: fall back to the mean pad normal's normal
            a = np.array([0.0, 0.0, 1.0])
        return a / np.linalg.norm(a)

    # ---------------------------------------------------------------- surface
    @cached_property
    def surface_samples(self) -> tuple[np.ndarray, np.ndarray]:
        """Area-weighted samples of all link surfaces, drawn once (seeded).

        Returns points : (S, 3) in their link frames, link : (S,) link index into ``tree.link_names``.
        """
        names = [n for n in self.tree.link_names if n in self.link_meshes]
        meshes = [self.link_meshes[n] for n in names]
        tri = np.concatenate([m.triangles for m in meshes])
        owner = np.concatenate([np.full(len(m.faces), self.tree.link_index(n)) for n, m in zip(names, meshes,
                                                                                               strict=True)])
        area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1) / 2
        rng = np.random.default_rng(HAND_SEED)
        face = rng.choice(len(tri), size=N_SURFACE_SAMPLES, p=area / area.sum())
        u, v = rng.random((2, N_SURFACE_SAMPLES))
        flip = u + v > 1
        u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
        t = tri[face]
        pts = t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])
        return pts, owner[face]

    def surface_clouds(self, x: np.ndarray, n_points: int = N_POINTS) -> np.ndarray:
        """Surface point clouds of the hand at configurations x : (B, d) -> (B, n_points, 3), root frame."""
        pts, link = self.surface_samples
        R, p = self.tree.link_poses(np.atleast_2d(x))
        world = np.einsum("bsij,sj->bsi", R[:, link], pts) + p[:, link]
        idx = farthest_point_sample(world, min(n_points, world.shape[1]))
        return np.take_along_axis(world, idx[..., None], axis=1)

    def meshes_at(self, x: np.ndarray) -> dict[str, trimesh.Trimesh]:
        """Each link mesh posed at one configuration x : (d,), in the root frame."""
        R, p = self.tree.link_poses(np.atleast_2d(x))
        out = {}
        for name, mesh in self.link_meshes.items():
            i = self.tree.link_index(name)
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R[0, i], p[0, i]
            out[name] = mesh.copy().apply_transform(T)
        return out
