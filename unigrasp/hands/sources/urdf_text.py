"""URDF text for primitive-geometry links: number formatting, inertials, shapes (procedural grippers)."""

from __future__ import annotations

import numpy as np

from unigrasp.hands.sources.procedural_spec import DECIMALS, Geom

#: One density for every primitive (kg/m^3): aluminium and plastic, roughly.
DENSITY = 1500.0


def num(x: float) -> str:
    s = f"{round(float(x), DECIMALS) + 0.0:.{DECIMALS}f}".rstrip("0").rstrip(".")
    return "0" if s in ("", "-0") else s


def vec(xs: tuple[float, ...] | list[float] | np.ndarray) -> str:
    return " ".join(num(x) for x in xs)


def inertial(geoms: list[Geom]) -> str:
    """Mass, centre of mass and inertia of the union of ``geoms`` (uniform density, overlaps ignored)."""
    masses, centres, inertias = [], [], []
    for shape, (a, b, c), centre in geoms:
        if shape == "box":
            m = DENSITY * a * b * c
            Ii = m / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
        elif shape == "cylinder":
            m = DENSITY * np.pi * a * a * b
            Ii = m * np.array([(3 * a * a + b * b) / 12.0, (3 * a * a + b * b) / 12.0, a * a / 2.0])
        else:
            m = DENSITY * 4.0 / 3.0 * np.pi * a**3
            Ii = np.full(3, 0.4 * m * a * a)
        masses.append(m)
        centres.append(centre)
        inertias.append(np.diag(Ii))
    mass, C = np.array(masses), np.array(centres)
    com = mass @ C / mass.sum()
    d = C - com
    # Parallel axes: I_com = sum I_i + m_i (|d|^2 E - d d^T)
    J = sum(inertias) + np.einsum("k,kij->ij", mass, np.einsum("ki,ki->k", d, d)[:, None, None] * np.eye(3)
                                  - d[:, :, None] * d[:, None, :])
    return (f'<inertial><origin xyz="{vec(com)}" rpy="0 0 0"/><mass value="{num(mass.sum())}"/>'
            f'<inertia ixx="{num(J[0, 0])}" ixy="{num(J[0, 1])}" ixz="{num(J[0, 2])}" iyy="{num(J[1, 1])}" '
            f'iyz="{num(J[1, 2])}" izz="{num(J[2, 2])}"/></inertial>')


def geometry(shape: str, size: tuple[float, float, float]) -> str:
    if shape == "box":
        return f'<box size="{vec(size)}"/>'
    if shape == "cylinder":
        return f'<cylinder radius="{num(size[0])}" length="{num(size[1])}"/>'
    return f'<sphere radius="{num(size[0])}"/>'
