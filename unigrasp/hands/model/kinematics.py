"""Batched forward kinematics and tip Jacobians, compiled once from a pinocchio model.

A hand's pinocchio model is compiled into flat numpy arrays (joint parents, placements, axes, types,
and the linear coupling of mimic joints to independent joints). Forward kinematics of every link and
Jacobians of tip points are then evaluated for B configurations at once; the only Python loop is over
the joints of the tree (tens), never over the batch.

Conventions:
    x : (B, d) float   -- independent joint values (mimic followers removed), radians / metres.
    q : (B, n) float   -- one value per movable joint, ``q = x @ A.T + b``.
    Poses are in the hand root link frame; rotations (B, k, 3, 3), translations (B, k, 3).
    Jacobians are ``[v; w]`` (B, k, 6, d): the linear velocity of the point and the angular
    velocity of its link, both in the root frame (pinocchio's LOCAL_WORLD_ALIGNED).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin

from unigrasp.errors import HandFormatError
from unigrasp.geometry import skew

_AXES = {"X": np.array([1.0, 0.0, 0.0]), "Y": np.array([0.0, 1.0, 0.0]), "Z": np.array([0.0, 0.0, 1.0])}


def _joint_kind(jm: pin.JointModel) -> tuple[bool, bool, np.ndarray]:
    """Return (is_prismatic, is_continuous, axis) of a 1-DoF pinocchio joint model."""
    name = jm.shortname()
    for prefix, prismatic, continuous in (
        ("JointModelRUB", False, True),
        ("JointModelR", False, False),
        ("JointModelP", True, False),
    ):
        tail = name[len(prefix):]
        if name.startswith(prefix) and tail in _AXES:
            return prismatic, continuous, _AXES[tail]
    unaligned = {
        "JointModelRevoluteUnaligned": (False, False),
        "JointModelRevoluteUnboundedUnaligned": (False, True),
        "JointModelPrismaticUnaligned": (True, False),
    }
    if name in unaligned:
        axis = np.asarray(jm.extract().axis, dtype=float)
        return (*unaligned[name], axis / np.linalg.norm(axis))
    raise HandFormatError(
        f"joint type {name} is not supported in a hand: use revolute, continuous or prismatic joints "
        "(floating, planar and spherical joints cannot be actuated fingers)"
    )


def se3_to_matrix(M: pin.SE3) -> np.ndarray:
    """(4, 4) homogeneous matrix of a pinocchio SE3."""
    return np.asarray(M.homogeneous, dtype=float)


@dataclass
class KinematicTree:
    """A hand's kinematics as flat arrays.

    Attributes:
        joint_names : n movable joint names, parents before children.
        parent : (n,) int, index of the parent movable joint, -1 for the root link.
        placement : (n, 4, 4) joint frame in its parent joint frame at q = 0 (root ones in the root frame).
        axis : (n, 3) unit motion axis in the joint frame.
        prismatic : (n,) bool; continuous : (n,) bool.
        A : (n, d), b : (n,) coupling ``q = A x + b`` (identity rows for independent joints).
        independent : d independent joint names.
        lower, upper : (d,) limits of the independent joints.
        link_names : m link names; link_joint : (m,) int index of the joint moving each link (-1: root);
        link_placement : (m, 4, 4) link frame in its joint frame.
        pin_model : the pinocchio model these arrays were compiled from (full, without mimic),
        pin_root : (4, 4) pose of the hand root link in pinocchio's world frame.
    """

    joint_names: list[str]
    parent: np.ndarray
    placement: np.ndarray
    axis: np.ndarray
    prismatic: np.ndarray
    continuous: np.ndarray
    A: np.ndarray
    b: np.ndarray
    independent: list[str]
    lower: np.ndarray
    upper: np.ndarray
    link_names: list[str]
    link_joint: np.ndarray
    link_placement: np.ndarray
    pin_model: pin.Model
    pin_root: np.ndarray

    @property
    def n(self) -> int:
        return len(self.joint_names)

    @property
    def dof(self) -> int:
        return len(self.independent)

    def link_index(self, name: str) -> int:
        try:
            return self.link_names.index(name)
        except ValueError:
            raise HandFormatError(f"no link named {name!r}; links are {self.link_names}") from None

    def ancestors(self, joint: int) -> np.ndarray:
        """(n,) bool mask of the joints that move ``joint`` (itself included); empty for -1."""
        mask = np.zeros(self.n, dtype=bool)
        while joint >= 0:
            mask[joint] = True
            joint = int(self.parent[joint])
        return mask

    def full_q(self, x: np.ndarray) -> np.ndarray:
        """(B, d) independent values -> (B, n) values of every movable joint."""
        return np.asarray(x, dtype=float) @ self.A.T + self.b

    # ---------------------------------------------------------------- kernels
    @cached_property
    def _levels(self) -> list[np.ndarray]:
        """Joint indices grouped by depth: a level's parents all lie in earlier levels."""
        depth = np.zeros(self.n, dtype=int)
        for i in range(self.n):
            depth[i] = 0 if self.parent[i] < 0 else depth[self.parent[i]] + 1
        return [np.flatnonzero(depth == d) for d in range(int(depth.max()) + 1)] if self.n else []

    @cached_property
    def _level_plan(self) -> list[tuple[np.ndarray, np.ndarray, bool]]:
        """Per level: its joints, their (padded) parents, and whether all hang on the root."""
        return [(lvl, self._parent_padded[lvl], bool(np.all(self._parent_padded[lvl] == self.n)))
                for lvl in self._levels]

    @cached_property
    def _revolute(self) -> np.ndarray:
        return (~self.prismatic).astype(float)

    @cached_property
    def _parent_padded(self) -> np.ndarray:
        """Parents with the root (-1) mapped to the padding slot n, which holds the identity."""
        return np.where(self.parent < 0, self.n, self.parent)

    @cached_property
    def _coupled(self) -> bool:
        """False when q = x (no mimic joints): the coupling product can be skipped."""
        return not (self.A.shape[0] == self.A.shape[1] and np.array_equal(self.A, np.eye(self.n))
                    and not self.b.any())

    @cached_property
    def _motion_tables(self) -> tuple[np.ndarray, np.ndarray]:
        """Per joint, M = [Rm; Rm K; Rm K^2] flattened to (n, 3, 9) with K = [axis]x, so that
        Rm Rq(th) = [1, sin th, 1 - cos th] . M (Rodrigues); and Rm axis, the prismatic travel
        direction in the parent frame, (n, 3)."""
        a = self.axis
        K = skew(a)
        Rm = self.placement[:, :3, :3]
        M = np.stack([Rm, Rm @ K, Rm @ K @ K], axis=1).reshape(self.n, 3, 9)
        return M, np.einsum("nij,nj->ni", Rm, a)

    @cached_property
    def _link_identity(self) -> np.ndarray:
        """(m,) True where a link frame coincides with its joint frame (no product needed)."""
        return np.all(np.abs(self.link_placement - np.eye(4)) < 1e-15, axis=(1, 2))

    # The kernels keep the batch on the LAST axis ((n, 3, 3, B) rotations): every elementwise op
    # then runs over contiguous length-B rows, about twice as fast as stacks of 3x3 matrices.
    # The public methods return batch-first views.
    def _joint_poses_T(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x : (B, d) -> R : (n + 1, 3, 3, B), p : (n + 1, 3, B); slot n is the identity (the root)."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        qT = self.A @ x.T + self.b[:, None] if self._coupled else np.ascontiguousarray(x.T)  # (n, B)
        B = qT.shape[1]
        R = np.empty((self.n + 1, 3, 3, B))
        p = np.empty((self.n + 1, 3, B))
        R[self.n] = np.eye(3)[..., None]
        p[self.n] = 0.0
        M, Rma = self._motion_tables
        # Every joint's local motion at once (they do not depend on the parents), then the tree, level by
        # level: Rm Rq(th) = [1, sin th, 1 - cos th] . M (Rodrigues), travel along Rm axis for prismatic.
        th = qT * self._revolute[:, None]
        coef = np.empty((self.n, 3, B))
        coef[:, 0] = 1.0
        coef[:, 1] = np.sin(th)
        coef[:, 2] = 1.0 - np.cos(th)
        Rl = np.einsum("nkm,nkb->nmb", M, coef).reshape(self.n, 3, 3, B)
        pl = self.placement[:, :3, 3, None] + (qT * self.prismatic[:, None])[:, None, :] * Rma[:, :, None]
        for lvl, par, is_root in self._level_plan:
            if is_root:
                R[lvl], p[lvl] = Rl[lvl], pl[lvl]
                continue
            Rp = R[par]
            R[lvl] = np.einsum("likb,lkjb->lijb", Rp, Rl[lvl])
            p[lvl] = p[par] + np.einsum("likb,lkb->lib", Rp, pl[lvl])
        return R, p

    def _link_poses_T(self, joints: tuple[np.ndarray, np.ndarray], idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Rj, pj = joints
        jl = np.where(self.link_joint[idx] < 0, self.n, self.link_joint[idx])
        R, p = Rj[jl], pj[jl]
        moved = np.flatnonzero(~self._link_identity[idx])
        if len(moved):
            Rp = R[moved]
            Tf = self.link_placement[idx[moved]]
            p[moved] = p[moved] + np.einsum("likb,lk->lib", Rp, Tf[:, :3, 3])
            R[moved] = np.einsum("likb,lkj->lijb", Rp, Tf[:, :3, :3])
        return R, p

    def joint_poses(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Root-frame poses of every joint frame after its motion, plus an identity slot at index n.

        x : (B, d) -> R : (B, n + 1, 3, 3), p : (B, n + 1, 3). Evaluated level by level of the tree,
        all joints of a level at once.
        """
        R, p = self._joint_poses_T(x)
        return np.moveaxis(R, -1, 0), np.moveaxis(p, -1, 0)

    def link_poses(self, x: np.ndarray, links: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Poses of links (all by default). x : (B, d) -> R : (B, m, 3, 3), p : (B, m, 3)."""
        idx = np.arange(len(self.link_names)) if links is None else np.asarray(links, dtype=int)
        R, p = self._link_poses_T(self._joint_poses_T(x), idx)
        return np.moveaxis(R, -1, 0), np.moveaxis(p, -1, 0)

    def _ancestor_table(self, links: np.ndarray) -> np.ndarray:
        """(k, D) indices of the joints moving each link, padded with n (the identity slot); cached."""
        key = tuple(int(i) for i in links)
        cache: dict[tuple[int, ...], np.ndarray] = self.__dict__.setdefault("_anc_cache", {})
        if key not in cache:
            cache[key] = self._ancestor_rows(links)
        return cache[key]

    def _ancestor_rows(self, links: np.ndarray) -> np.ndarray:
        rows = [np.flatnonzero(self.ancestors(int(j))) for j in self.link_joint[links]]
        D = max([len(r) for r in rows] + [1])
        table = np.full((len(rows), D), self.n, dtype=int)
        for k, r in enumerate(rows):
            table[k, : len(r)] = r
        return table

    def point_jacobians(
        self, x: np.ndarray, links: np.ndarray, offsets: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, link rotations and Jacobians of points fixed on links.

        x : (B, d); links : (k,) link indices; offsets : (k, 3) point in each link frame.
        Returns p : (B, k, 3), R : (B, k, 3, 3), J : (B, k, 6, d) with rows [v; w] in the root frame.
        """
        p, R, J, _, _ = self.fk_and_point_jacobians(x, links, offsets, all_links=False)
        return p, R, J

    def fk_and_point_jacobians(
        self, x: np.ndarray, links: np.ndarray, offsets: np.ndarray, all_links: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
        """:meth:`point_jacobians` plus, with ``all_links``, the poses of every link, (B, m, 3, 3) and
        (B, m, 3), from the same pass (None otherwise). Only the joints that move each point are
        evaluated (a table of ancestors, padded)."""
        joints = self._joint_poses_T(x)
        Rj, pj = joints
        links = np.asarray(links, dtype=int)
        Rl, pl = self._link_poses_T(joints, links)
        p = pl + np.einsum("kijb,kj->kib", Rl, np.asarray(offsets, dtype=float))  # (k, 3, B)
        anc = self._ancestor_table(links)  # (k, D)
        axis = np.vstack([self.axis, np.zeros((1, 3))])
        w = np.einsum("kdijb,kdj->kdib", Rj[anc], axis[anc])  # (k, D, 3, B); zero on padding
        r = p[:, None] - pj[anc]
        cross = np.stack([w[:, :, 1] * r[:, :, 2] - w[:, :, 2] * r[:, :, 1],
                          w[:, :, 2] * r[:, :, 0] - w[:, :, 0] * r[:, :, 2],
                          w[:, :, 0] * r[:, :, 1] - w[:, :, 1] * r[:, :, 0]], axis=2)
        prism = np.append(self.prismatic, False)[anc][:, :, None, None]
        k, B = p.shape[0], p.shape[2]
        Jq = np.zeros((k, 6, self.n + 1, B))
        kk = np.broadcast_to(np.arange(k)[:, None], anc.shape)
        Jq[kk, :3, anc] = np.where(prism, w, cross)
        Jq[kk, 3:, anc] = np.where(prism, 0.0, w)
        Jq = Jq[:, :, : self.n]
        J = np.einsum("ksnb,nd->bksd", Jq, self.A, optimize=True) if self._coupled else Jq.transpose(3, 0, 1, 2)
        Ra: np.ndarray | None = None
        pa: np.ndarray | None = None
        if all_links:
            Ra, pa = self._link_poses_T(joints, np.arange(len(self.link_names)))
            Ra, pa = np.moveaxis(Ra, -1, 0), np.moveaxis(pa, -1, 0)
        return np.moveaxis(p, -1, 0), np.moveaxis(Rl, -1, 0), J, Ra, pa

    # ---------------------------------------------------------------- pinocchio bridge
    def pin_model_with_points(self, links: np.ndarray, offsets: np.ndarray) -> tuple[pin.Model, list[int]]:
        """A copy of ``pin_model`` with an operational frame at each point (k,) link + (k, 3) offset, and
        the frame ids: pinocchio's own view of our tip points (tests and benchmarks compare with it)."""
        model = self.pin_model.copy()
        ids = []
        for k, li in enumerate(links):
            f = model.frames[model.getFrameId(self.link_names[int(li)])]
            M = f.placement * pin.SE3(np.eye(3), np.asarray(offsets[k], dtype=float))
            ids.append(model.addFrame(pin.Frame(f"point{k}", f.parentJoint, f.parentFrame, M, pin.FrameType.OP_FRAME)))
        return model, ids

    def pin_q(self, x: np.ndarray) -> np.ndarray:
        """(d,) independent values -> pinocchio configuration of ``pin_model`` (continuous as cos/sin)."""
        q = self.full_q(np.atleast_2d(x))[0]
        out = pin.neutral(self.pin_model)
        for i, name in enumerate(self.joint_names):
            jm = self.pin_model.joints[self.pin_model.getJointId(name)]
            if self.continuous[i]:
                out[jm.idx_q : jm.idx_q + 2] = np.cos(q[i]), np.sin(q[i])
            else:
                out[jm.idx_q] = q[i]
        return out


def compile_tree(
    model: pin.Model,
    root_link: str,
    couplings: dict[str, tuple[str, float, float]],
    limits: dict[str, tuple[float, float]] | None = None,
    warnings: list[str] | None = None,
) -> KinematicTree:
    """Compile a pinocchio model (1-DoF joints only, no mimic joints) into a :class:`KinematicTree`.

    ``root_link`` must not be moved by any joint: its frame becomes the hand frame.
    ``couplings`` maps a follower joint to (leader, multiplier, offset): ``q_f = m q_l + o``; leaders
    must be independent (resolve chains before). ``limits`` overrides joint limits (continuous joints
    get CONTINUOUS_LIMITS by the caller). A leader's range is narrowed so that its followers stay within
    their own limits (each narrowing appended to ``warnings``); a coupling that cannot is refused.
    """
    from unigrasp.constants import CONTINUOUS_LIMITS

    names = [model.names[i] for i in range(1, model.njoints)]
    n = len(names)
    parent = np.array([model.parents[i] - 1 for i in range(1, model.njoints)], dtype=int)
    placement = np.stack([se3_to_matrix(model.jointPlacements[i]) for i in range(1, model.njoints)]) if n else (
        np.zeros((0, 4, 4))
    )
    kinds = [_joint_kind(model.joints[i]) for i in range(1, model.njoints)]
    prismatic = np.array([k[0] for k in kinds], dtype=bool)
    continuous = np.array([k[1] for k in kinds], dtype=bool)
    axis = np.array([k[2] for k in kinds], dtype=float).reshape(n, 3)

    # The root link frame becomes the origin: its world pose must not depend on q.
    fid = model.getFrameId(root_link)
    if fid >= model.nframes:
        raise HandFormatError(f"root link {root_link!r} not found")
    root_frame = model.frames[fid]
    if root_frame.parentJoint != 0:
        raise HandFormatError(f"root link {root_link!r} is moved by joint {model.names[root_frame.parentJoint]}")
    pin_root = se3_to_matrix(root_frame.placement)
    root_inv = np.linalg.inv(pin_root)
    placement[parent < 0] = root_inv @ placement[parent < 0]

    links = [f for f in model.frames if f.type == pin.FrameType.BODY]
    link_names = [f.name for f in links]
    link_joint = np.array([f.parentJoint - 1 for f in links], dtype=int)
    link_placement = np.stack([se3_to_matrix(f.placement) for f in links])
    link_placement[link_joint < 0] = root_inv @ link_placement[link_joint < 0]

    for f, (leader, _, _) in couplings.items():
        if f not in names or leader not in names:
            raise HandFormatError(f"coupling {f} -> {leader} names a joint that does not exist")
        if leader in couplings:
            raise HandFormatError(f"coupling chain {f} -> {leader} -> {couplings[leader][0]} is not resolved")
    independent = [j for j in names if j not in couplings]
    A = np.zeros((n, len(independent)))
    b = np.zeros(n)
    for i, j in enumerate(names):
        if j in couplings:
            leader, m, o = couplings[j]
            A[i, independent.index(leader)] = m
            b[i] = o
        else:
            A[i, independent.index(j)] = 1.0
    lower = np.empty(len(independent))
    upper = np.empty(len(independent))
    for k, j in enumerate(independent):
        i = names.index(j)
        jid = model.getJointId(j)
        iq = model.joints[jid].idx_q
        if limits and j in limits:
            lower[k], upper[k] = limits[j]
        elif continuous[i]:
            lower[k], upper[k] = CONTINUOUS_LIMITS
        else:
            lower[k], upper[k] = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
        if not (np.isfinite(lower[k]) and np.isfinite(upper[k])) or lower[k] > upper[k]:
            raise HandFormatError(
                f"joint {j} has limits [{lower[k]}, {upper[k]}]: give it finite <limit lower upper> with "
                "lower <= upper"
            )
    _keep_followers_in_limits(model, names, continuous, couplings, independent, lower, upper, warnings)
    return KinematicTree(
        joint_names=names, parent=parent, placement=placement, axis=axis, prismatic=prismatic,
        continuous=continuous, A=A, b=b, independent=independent, lower=lower, upper=upper,
        link_names=link_names, link_joint=link_joint, link_placement=link_placement,
        pin_model=model, pin_root=pin_root,
    )


def _keep_followers_in_limits(model: pin.Model, names: list[str], continuous: np.ndarray,
                              couplings: dict[str, tuple[str, float, float]], independent: list[str],
                              lower: np.ndarray, upper: np.ndarray, warnings: list[str] | None) -> None:
    """Narrow (in place) each leader's [lower, upper] to the values that keep every follower
    q_f = m q_l + o within the follower's own limits: joint values returned anywhere then lie within the
    description's limits. A follower whose limits are a single value (files write 0 0 for mimic joints)
    or that is continuous constrains nothing."""
    for f, (leader, m, o) in couplings.items():
        i = names.index(f)
        iq = model.joints[model.getJointId(f)].idx_q
        lf, uf = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
        if continuous[i] or m == 0.0 or not (np.isfinite(lf) and np.isfinite(uf)) or uf - lf < 1e-9:
            continue
        k = independent.index(leader)
        lo, hi = sorted(((lf - o) / m, (uf - o) / m))
        new_lo, new_hi = max(lower[k], lo), min(upper[k], hi)
        if new_hi - new_lo < 1e-9 < upper[k] - lower[k]:
            raise HandFormatError(
                f"joint {f} = {m:g} * {leader} + {o:g} leaves {f}'s limits [{lf:g}, {uf:g}] for every value of "
                f"{leader} in [{lower[k]:g}, {upper[k]:g}]: fix the mimic multiplier or offset, or the limits"
            )
        if new_lo > lower[k] + 1e-9 or new_hi < upper[k] - 1e-9:
            msg = (f"{leader}'s range [{lower[k]:.4g}, {upper[k]:.4g}] narrowed to [{new_lo:.4g}, {new_hi:.4g}] so "
                   f"that {f} = {m:g} * {leader} + {o:g} stays within its limits [{lf:.4g}, {uf:.4g}]")
            if warnings is not None:
                warnings.append(msg)
            lower[k], upper[k] = new_lo, new_hi
