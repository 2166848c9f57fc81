"""Triangle meshes for the page: the robot's collision primitives, polygons, sheets.

Plain numpy, no viewer: each function returns ``(vertices (V, 3) [m], faces (F, 3))`` in
the primitive's own frame, with MuJoCo's conventions (box and cylinder centred on the
origin, capsule and cylinder along z, sizes as MuJoCo's half-lengths).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from planner.errors import InputError
from planner.model import Robot

__all__ = [
    "Mesh",
    "GeomMesh",
    "box_mesh",
    "capsule_mesh",
    "cylinder_mesh",
    "sphere_mesh",
    "polygon_mesh",
    "sheet_mesh",
    "robot_geom_meshes",
    "LINK_COLOURS",
]

Mesh = tuple[np.ndarray, np.ndarray]

LINK_COLOURS: tuple[tuple[int, int, int], ...] = (
    (120, 120, 128),  # base
    (66, 133, 244),  # shoulder
    (244, 160, 0),  # upper arm
    (15, 157, 88),  # lower arm
    (171, 71, 188),  # wrist
    (219, 68, 55),  # gripper
    (0, 172, 193),  # moving jaw
)
"""Colours per link, base to tool; bodies past the last are coloured like it."""


def box_mesh(half: np.ndarray) -> Mesh:
    """A box with half-lengths ``half`` (3,) [m], centred on the origin."""
    hx, hy, hz = (float(h) for h in half)
    v = np.array(
        [[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
        dtype=float,
    )
    # vertex index = 4 * (sx > 0) + 2 * (sy > 0) + (sz > 0); outward counter-clockwise faces
    f = np.array(
        [
            [0, 1, 3],
            [0, 3, 2],  # -x
            [4, 6, 7],
            [4, 7, 5],  # +x
            [0, 4, 5],
            [0, 5, 1],  # -y
            [2, 3, 7],
            [2, 7, 6],  # +y
            [0, 2, 6],
            [0, 6, 4],  # -z
            [1, 5, 7],
            [1, 7, 3],  # +z
        ],
        dtype=np.uint32,
    )
    return v, f


def _lathe(profile: np.ndarray, segments: int) -> Mesh:
    """Turn a profile of (radius, z) points (top to bottom, radius 0 at both ends) about z."""
    n = len(profile)
    t = np.linspace(0.0, 2 * math.pi, segments, endpoint=False)
    r, z = profile[:, 0], profile[:, 1]
    grid = np.empty((n, segments, 3))
    grid[:, :, 0] = r[:, None] * np.cos(t)[None, :]
    grid[:, :, 1] = r[:, None] * np.sin(t)[None, :]
    grid[:, :, 2] = z[:, None]
    v = grid.reshape(-1, 3)
    faces = []
    for i in range(n - 1):
        for j in range(segments):
            a, b = i * segments + j, i * segments + (j + 1) % segments
            c, d = a + segments, b + segments
            faces.append([a, c, d])
            faces.append([a, d, b])
    return v, np.array(faces, dtype=np.uint32)


def sphere_mesh(radius: float, segments: int = 20) -> Mesh:
    """A sphere of ``radius`` [m] about the origin."""
    phi = np.linspace(0.0, math.pi, segments // 2 + 1)
    profile = np.column_stack([radius * np.sin(phi), radius * np.cos(phi)])
    return _lathe(profile, segments)


def capsule_mesh(radius: float, half_length: float, segments: int = 20) -> Mesh:
    """A capsule along z: a cylinder of ``radius`` from -half_length to +half_length with
    hemispherical caps (MuJoCo's capsule)."""
    k = segments // 4 + 1
    phi = np.linspace(0.0, math.pi / 2, k)
    top = np.column_stack([radius * np.sin(phi), half_length + radius * np.cos(phi)])
    bottom = np.column_stack([radius * np.cos(phi), -half_length - radius * np.sin(phi)])
    return _lathe(np.vstack([top, bottom]), segments)


def cylinder_mesh(radius: float, half_length: float, segments: int = 24) -> Mesh:
    """A closed cylinder along z from -half_length to +half_length."""
    h = half_length
    profile = np.array([[0.0, h], [radius, h], [radius, h], [radius, -h], [radius, -h], [0, -h]])
    return _lathe(profile, segments)


def _signed_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _triangulate(poly: np.ndarray) -> np.ndarray:
    """Ear clipping of a simple polygon (N, 2), counter-clockwise; (N - 2, 3) indices."""
    idx = list(range(len(poly)))
    tris = []

    def inside(p, a, b, c) -> bool:
        d1 = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
        d2 = (c[0] - b[0]) * (p[1] - b[1]) - (c[1] - b[1]) * (p[0] - b[0])
        d3 = (a[0] - c[0]) * (p[1] - c[1]) - (a[1] - c[1]) * (p[0] - c[0])
        return d1 >= 0 and d2 >= 0 and d3 >= 0

    guard = 0
    while len(idx) > 3 and guard < 10 * len(poly) ** 2:
        guard += 1
        n = len(idx)
        for k in range(n):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % n]
            a, b, c = poly[i0], poly[i1], poly[i2]
            cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
            if cross <= 1e-15:
                continue  # reflex or degenerate corner: not an ear
            if any(inside(poly[j], a, b, c) for j in idx if j not in (i0, i1, i2)):
                continue
            tris.append([i0, i1, i2])
            del idx[k]
            break
        else:
            break  # no ear found (not a simple polygon): stop with what we have
    if len(idx) == 3:
        tris.append(idx)
    return np.array(tris, dtype=np.uint32).reshape(-1, 3)


def polygon_mesh(polygon, z_bottom: float, z_top: float) -> Mesh:
    """A prism over a simple polygon of (x, y) vertices [m], between two heights."""
    poly = np.asarray(polygon, dtype=float).reshape(-1, 2)
    if len(poly) < 3 or not np.all(np.isfinite(poly)):
        raise InputError(f"a polygon needs at least three finite vertices, got {len(poly)}")
    if _signed_area(poly) < 0:
        poly = poly[::-1]
    n = len(poly)
    tris = _triangulate(poly)
    v = np.vstack(
        [np.column_stack([poly, np.full(n, z_top)]), np.column_stack([poly, np.full(n, z_bottom)])]
    )
    faces = [tris, tris[:, ::-1] + n]
    side = []
    for i in range(n):
        j = (i + 1) % n
        side += [[i, i + n, j + n], [i, j + n, j]]
    faces.append(np.array(side, dtype=np.uint32))
    return v, np.vstack(faces).astype(np.uint32)


def sheet_mesh(x0: float, x1: float, z0: float, z1: float) -> Mesh:
    """A rectangle in the local x-z plane (y = 0), for the arm plane."""
    v = np.array([[x0, 0, z0], [x1, 0, z0], [x1, 0, z1], [x0, 0, z1]], dtype=float)
    return v, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)


@dataclass(frozen=True, eq=False)
class GeomMesh:
    """One collision geom of the robot model, as a mesh in its body's frame.

    Attributes:
        name: the geom's name in the model ("" if unnamed).
        body_id: the MuJoCo body it belongs to.
        vertices: (V, 3) [m] in the body frame.
        faces: (F, 3) vertex indices.
        colour: (r, g, b) 0..255, by link.
    """

    name: str
    body_id: int
    vertices: np.ndarray
    faces: np.ndarray
    colour: tuple[int, int, int]


def _link_index(robot: Robot) -> dict[int, int]:
    """Body id -> link number: 0 for bodies before the first chain joint, i + 1 for bodies
    moved by chain joint i and no later one."""
    model = robot.model
    joint_bodies = [int(model.jnt_bodyid[model.joint(n).id]) for n in robot.joint_names]
    out = {}
    for b in range(model.nbody):
        link, a = 0, b
        while a > 0:
            if a in joint_bodies:
                link = joint_bodies.index(a) + 1
                break
            a = int(model.body_parentid[a])
        if link == 5 and b != joint_bodies[4]:  # bodies hanging off the gripper (the jaw)
            link = 6
        out[b] = link
    return out


def robot_geom_meshes(robot: Robot) -> list[GeomMesh]:
    """Every box, capsule, cylinder, sphere and ellipsoid geom of the robot's model, as a
    mesh in its body frame, coloured by link (planes and height fields are left out)."""
    model = robot.model
    links = _link_index(robot)
    out = []
    T = mujoco.mjtGeom
    for g in range(model.ngeom):
        kind = int(model.geom_type[g])
        size = model.geom_size[g]
        if kind == T.mjGEOM_BOX:
            v, f = box_mesh(size)
        elif kind == T.mjGEOM_CAPSULE:
            v, f = capsule_mesh(float(size[0]), float(size[1]))
        elif kind == T.mjGEOM_CYLINDER:
            v, f = cylinder_mesh(float(size[0]), float(size[1]))
        elif kind == T.mjGEOM_SPHERE:
            v, f = sphere_mesh(float(size[0]))
        elif kind == T.mjGEOM_ELLIPSOID:
            v, f = sphere_mesh(1.0)
            v = v * size[None, :3]
        else:
            continue
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, model.geom_quat[g])
        v = v @ R.reshape(3, 3).T + model.geom_pos[g]
        body = int(model.geom_bodyid[g])
        colour = LINK_COLOURS[min(links.get(body, 0), len(LINK_COLOURS) - 1)]
        out.append(GeomMesh(model.geom(g).name, body, v, f, colour))
    return out
