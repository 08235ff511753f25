"""Pictures and 3-D scenes of grasps: the object cloud, the contacts with their normals, the hand at its IK pose.

A grasp that passes the oracle but looks wrong here means the oracle is wrong, so look at them.

- :func:`render_grasps`: a PNG with every grasp it is given, in a grid, each from two sides; the hand
  drawn as shaded link meshes (decimated to DRAW_FACES_PER_LINK faces for drawing).
- :func:`grasp_scene` / :func:`write_glb`: the same as a glTF scene any 3-D viewer opens, node by node:
  ``cloud`` (a point cloud), and per grasp i a group ``grasp{i}`` holding ``grasp{i}_hand`` (the hand root
  at the grasp pose) with one child node per link (``grasp{i}_{link}``, the link's full mesh at its FK
  pose), ``grasp{i}_contact_{finger}`` spheres at the contacts and ``grasp{i}_normals`` arrows.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import trimesh

from unigrasp.grasp.response import Grasp
from unigrasp.hands.model.hand import Hand
from unigrasp.hands.upload.meshes import simplify
from unigrasp.viz import pyplot, save_figure, set_axes_equal

#: Drawn length of a contact normal, metres.
NORMAL_LENGTH = 0.02
#: Faces per link mesh in the pictures at most (drawing cost; the scenes keep the full meshes).
DRAW_FACES_PER_LINK = 400
#: Panels per row of the picture's grid, unless asked otherwise.
DEFAULT_COLUMNS = 4
#: Radius of a contact sphere and of a normal arrow's shaft in the scenes, metres.
CONTACT_RADIUS = 0.003
NORMAL_RADIUS = 0.0006
#: The two sides each grasp is drawn from: (elevation, azimuth), degrees.
VIEWS = ((25.0, -60.0), (10.0, 30.0))

_LINK_COLOURS = np.array([[0.30, 0.50, 0.80], [0.35, 0.62, 0.75], [0.45, 0.45, 0.78], [0.30, 0.60, 0.62]])
_CLOUD_RGBA = np.array([140, 140, 140, 255], dtype=np.uint8)
_CONTACT_RGBA = np.array([220, 30, 30, 255], dtype=np.uint8)
_NORMAL_RGBA = np.array([200, 60, 20, 255], dtype=np.uint8)


def _posed(g: Grasp) -> bool:
    return g.R is not None and g.t is not None and g.x is not None


def draw_triangles(hand: Hand, max_faces: int = DRAW_FACES_PER_LINK) -> tuple[np.ndarray, np.ndarray]:
    """The hand's link meshes decimated for drawing: triangles (T, 3, 3) in their link frames and
    owner (T,) their link index into ``tree.link_names``."""
    tris, owner = [np.zeros((0, 3, 3))], [np.zeros(0, dtype=int)]
    for name, mesh in hand.link_meshes.items():
        small = simplify(mesh, max_faces)
        tris.append(np.asarray(small.triangles, dtype=float))
        owner.append(np.full(len(small.faces), hand.tree.link_index(name)))
    return np.concatenate(tris), np.concatenate(owner)


def posed_triangles(hand: Hand, grasps: list[Grasp], tris: np.ndarray, owner: np.ndarray) -> np.ndarray:
    """(G, T, 3, 3) the triangles in the cloud frame for G posed grasps: link FK at x, then the root pose."""
    X = np.stack([np.asarray(g.x, dtype=float) for g in grasps]).reshape(len(grasps), hand.dof)
    Rl, pl = hand.link_poses(X)  # (G, m, 3, 3), (G, m, 3)
    local = np.einsum("gtij,tvj->gtvi", Rl[:, owner], tris) + pl[:, owner, None]
    R = np.stack([np.asarray(g.R, dtype=float) for g in grasps])
    t = np.stack([np.asarray(g.t, dtype=float) for g in grasps])
    return np.einsum("gij,gtvj->gtvi", R, local) + t[:, None, None]


def shade(tris: np.ndarray, base: np.ndarray, elev: float, azim: float) -> np.ndarray:
    """(T, 4) RGBA per triangle (T, 3, 3): base (T, 3) colours lit from the camera of view (elev, azim)."""
    e, a = math.radians(elev), math.radians(azim)
    light = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-15)
    lit = 0.35 + 0.65 * np.abs(n @ light)  # two-sided: decimated meshes need not keep their winding
    return np.concatenate([np.clip(base * lit[:, None], 0, 1), np.full((len(tris), 1), 0.85)], axis=1)


def render_grasps(hand: Hand, points: np.ndarray, normals: np.ndarray, grasps: list[Grasp], out: Path,
                  title: str = "", columns: int | None = None) -> Path:
    """PNG of every grasp, ``columns`` to a row (default up to DEFAULT_COLUMNS), each from two sides:
    cloud (grey), contacts (red) with their surface normals, the hand's shaded link meshes at the IK pose
    (blue), its approach direction (green). A grasp without IK (no pose) shows its contacts only."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    plt = pyplot()
    shown: list[Grasp | None] = list(grasps) or [None]
    cols = max(1, min(columns or DEFAULT_COLUMNS, len(shown)))
    rows = math.ceil(len(shown) / cols)
    fig = plt.figure(figsize=(4.5 * cols, 4.5 * len(VIEWS) * rows))
    tris, owner = draw_triangles(hand)
    posed = [g for g in grasps if _posed(g)]
    world = posed_triangles(hand, posed, tris, owner) if posed and len(tris) else np.zeros((len(posed), 0, 3, 3))
    base = _LINK_COLOURS[owner % len(_LINK_COLOURS)]
    cloud_pts = points[:: max(1, len(points) // 1500)]
    j = 0
    for c, g in enumerate(shown):
        hand_tris = None
        if g is not None and _posed(g):
            hand_tris, j = world[j], j + 1
        for v, (elev, azim) in enumerate(VIEWS):
            row = (c // cols) * len(VIEWS) + v
            ax = fig.add_subplot(rows * len(VIEWS), cols, row * cols + c % cols + 1, projection="3d")
            ax.computed_zorder = False  # draw in order: cloud, hand over it, contacts on top
            ax.scatter(*cloud_pts.T, s=1, c="0.55", alpha=0.5, depthshade=False, zorder=1)
            everything = [points]
            if hand_tris is not None and len(hand_tris):
                ax.add_collection3d(Poly3DCollection(hand_tris, facecolors=shade(hand_tris, base, elev, azim),
                                                     edgecolors="none", zorder=2))
                everything.append(hand_tris.reshape(-1, 3))
            if g is not None:
                cp, cn = points[g.indices], normals[g.indices]
                ax.scatter(*cp.T, s=45, c="red", depthshade=False, zorder=3)
                ax.quiver(*cp.T, *(cn * NORMAL_LENGTH).T, color="red", linewidth=2, zorder=3)
                for f, p in zip(hand.fingers, cp, strict=True):
                    ax.text(*p, f" {f.name}", fontsize=7, color="darkred", zorder=4)
                if _posed(g):
                    assert g.R is not None and g.t is not None
                    ax.quiver(*g.t, *(g.R @ hand.approach * 0.05), color="green", linewidth=2, zorder=3)
                ik = f", IK {(g.ik_error_m or 0.0) * 1e3:.2f} mm" if _posed(g) else ", no IK"
                ax.set_title(f"#{c + 1}: Q={g.quality:.3g}{ik}", fontsize=9)
            set_axes_equal(ax, np.vstack(everything))
            ax.view_init(elev=elev, azim=azim)
            ax.set_xticks([])  # ticks cost most of the drawing time, and the scale is the object's
            ax.set_yticks([])
            ax.set_zticks([])
    fig.suptitle(title or f"{hand.name}: {len(grasps)} grasp(s)", fontsize=11)
    return save_figure(fig, out)


def _translation(p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _arrows(points: np.ndarray, normals: np.ndarray, length: float) -> trimesh.Trimesh:
    """Thin cylinders from each point along its normal, as one mesh (viewers draw lines one pixel wide)."""
    parts = [trimesh.creation.cylinder(radius=NORMAL_RADIUS, segment=np.stack([p, p + n * length]), sections=8)
             for p, n in zip(points, normals, strict=True)]
    offsets = np.cumsum([0] + [len(m.vertices) for m in parts[:-1]])
    faces = np.concatenate([m.faces + o for m, o in zip(parts, offsets, strict=True)])
    return trimesh.Trimesh(np.concatenate([m.vertices for m in parts]), faces,
                           face_colors=np.tile(_NORMAL_RGBA, (len(faces), 1)), process=False)


def grasp_scene(hand: Hand, points: np.ndarray, normals: np.ndarray, grasps: list[Grasp]) -> trimesh.Scene:
    """A trimesh scene of the cloud and every grasp (node names in the module docstring); each link mesh
    is stored once and instanced at every grasp."""
    scene = trimesh.Scene()
    P = np.asarray(points, dtype=float)
    scene.add_geometry(trimesh.PointCloud(P, colors=np.tile(_CLOUD_RGBA, (len(P), 1))), geom_name="cloud",
                       node_name="cloud")
    ico = trimesh.creation.icosphere(subdivisions=2, radius=CONTACT_RADIUS)
    sphere = trimesh.Trimesh(ico.vertices, ico.faces, face_colors=np.tile(_CONTACT_RGBA, (len(ico.faces), 1)),
                             process=False)
    scene.geometry["contact"] = sphere  # geometry without a node of its own: instanced at each contact
    meshes = {}
    for k, (name, mesh) in enumerate(hand.link_meshes.items()):
        rgba = (np.append(_LINK_COLOURS[k % len(_LINK_COLOURS)], 1.0) * 255).astype(np.uint8)
        meshes[name] = f"link_{name}"
        scene.geometry[meshes[name]] = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False,
                                                       face_colors=np.tile(rgba, (len(mesh.faces), 1)))
    base = scene.graph.base_frame
    posed = [g for g in grasps if _posed(g)]
    link_R, link_p = (hand.link_poses(np.stack([np.asarray(g.x, dtype=float) for g in posed]).reshape(
        len(posed), hand.dof)) if posed else (np.zeros((0, 0, 3, 3)), np.zeros((0, 0, 3))))
    j = 0
    for i, g in enumerate(grasps, start=1):
        group = f"grasp{i}"
        scene.graph.update(frame_from=base, frame_to=group, matrix=np.eye(4))
        if _posed(g):
            assert g.R is not None and g.t is not None
            root = np.eye(4)
            root[:3, :3], root[:3, 3] = g.R, g.t
            scene.graph.update(frame_from=group, frame_to=f"{group}_hand", matrix=root)
            for name, geom in meshes.items():
                li = hand.tree.link_index(name)
                T = np.eye(4)
                T[:3, :3], T[:3, 3] = link_R[j, li], link_p[j, li]
                scene.graph.update(frame_from=f"{group}_hand", frame_to=f"{group}_{name}", matrix=T, geometry=geom)
            j += 1
        idx = np.asarray(g.indices, dtype=int)
        for f, p in zip(hand.fingers, P[idx], strict=True):
            scene.graph.update(frame_from=group, frame_to=f"{group}_contact_{f.name}", matrix=_translation(p),
                               geometry="contact")
        if len(idx):
            scene.geometry[f"{group}_normals"] = _arrows(P[idx], np.asarray(normals, dtype=float)[idx], NORMAL_LENGTH)
            scene.graph.update(frame_from=group, frame_to=f"{group}_normals", matrix=np.eye(4),
                               geometry=f"{group}_normals")
    return scene


def write_glb(hand: Hand, points: np.ndarray, normals: np.ndarray, grasps: list[Grasp], out: Path) -> Path:
    """Write :func:`grasp_scene` as a binary glTF (.glb) file (folders created); ``trimesh.load`` reads it back."""
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(grasp_scene(hand, points, normals, grasps).export(file_type="glb"))
    return path
