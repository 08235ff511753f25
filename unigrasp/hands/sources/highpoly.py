"""A generated high-poly hand: the registration-cost fixture (issue 8: a 16-DoF hand, ~20 k faces per link).

Real vendor hands ship STL meshes of 10-50 k faces per link; registration (pads, hulls, surface samples)
must stay bounded on them. :func:`write_high_poly_hand` writes such a hand as a URDF bundle on disk:
``fingers`` fingers of ``joints`` revolute joints each (a spread joint about the finger's x, then curl
joints about y), every link -- palm included -- an ellipsoid mesh of ``faces_per_link`` faces or more
(an icosphere subdivided until it has that many), saved as binary STL. Fingers stand on a circle of the
palm's top face, pointing along +z, and curl towards the z axis as their joints increase.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

#: Phalanx length and radius (m), palm radius and height (m).
PHALANX_M, PHALANX_R_M, PALM_R_M, PALM_H_M = 0.04, 0.01, 0.05, 0.03


def _ellipsoid(faces: int, radii: tuple[float, float, float], centre: tuple[float, float, float]) -> trimesh.Trimesh:
    sub = 0
    while 20 * 4**sub < faces:
        sub += 1
    m = trimesh.creation.icosphere(subdivisions=sub, radius=1.0)
    m.apply_scale(radii)
    m.apply_translation(centre)
    return m


def _link(name: str) -> str:
    return (f'  <link name="{name}">\n    <inertial><mass value="0.05"/><inertia ixx="1e-5" iyy="1e-5" '
            f'izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial>\n'
            f'    <visual><geometry><mesh filename="meshes/{name}.stl"/></geometry></visual>\n'
            f'    <collision><geometry><mesh filename="meshes/{name}.stl"/></geometry></collision>\n  </link>\n')


def write_high_poly_hand(folder: Path, faces_per_link: int = 20_000, fingers: int = 4, joints: int = 4) -> Path:
    """Write the hand (``high_poly_hand.urdf`` and ``meshes/*.stl``) into ``folder``; return the URDF path.

    DoF = fingers x joints (16 by default); tips are ``f{i}_link{joints - 1}``.
    """
    if fingers < 2 or joints < 1 or faces_per_link < 20:
        raise ValueError("a hand needs 2 or more fingers, 1 or more joints each, 20 or more faces per link")
    folder = Path(folder)
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    parts = ['<?xml version="1.0"?>\n<robot name="high_poly_hand">\n', _link("palm")]
    meshes = {"palm": _ellipsoid(faces_per_link, (PALM_R_M, PALM_R_M, PALM_H_M / 2), (0, 0, PALM_H_M / 2))}
    for i in range(fingers):
        a = 2 * np.pi * i / fingers
        # the finger frame: x points to the z axis (inward), so curling about +y closes the finger
        xyz = f"{0.7 * PALM_R_M * np.cos(a):.9f} {0.7 * PALM_R_M * np.sin(a):.9f} {PALM_H_M:.9f}"
        parent, origin = "palm", f'xyz="{xyz}" rpy="0 0 {a + np.pi:.9f}"'
        for k in range(joints):
            link = f"f{i}_link{k}"
            axis, lo, hi = ("1 0 0", -0.3, 0.3) if k == 0 and joints > 1 else ("0 1 0", 0.0, 1.2)
            parts.append(_link(link))
            parts.append(f'  <joint name="f{i}_joint{k}" type="revolute">\n    <parent link="{parent}"/>'
                         f'<child link="{link}"/>\n    <origin {origin}/><axis xyz="{axis}"/>\n'
                         f'    <limit lower="{lo}" upper="{hi}" effort="1" velocity="1"/>\n  </joint>\n')
            length = PHALANX_R_M * 1.5 if k == 0 and joints > 1 else PHALANX_M
            meshes[link] = _ellipsoid(faces_per_link, (PHALANX_R_M, PHALANX_R_M, length / 2), (0, 0, length / 2))
            parent, origin = link, f'xyz="0 0 {length:.9f}" rpy="0 0 0"'
    parts.append("</robot>\n")
    for name, mesh in meshes.items():
        mesh.export(folder / "meshes" / f"{name}.stl")
    path = folder / "high_poly_hand.urdf"
    path.write_text("".join(parts))
    return path
