"""Spheres that stand for an arm's collision geometry in the hand-over optimiser.

Distances between capsules and boxes are not smooth; distances between spheres are. Each
collision geom of the arm's MuJoCo model is covered by spheres fixed to the chain frame
that moves it (:func:`planner.kinematics.joint_frames`): a capsule or cylinder by spheres
of radius ``r + inflate`` spaced along its axis close enough to contain it, a box by the
spheres circumscribing a grid of cells (split until each sphere is at most ``2 inflate``
wider than the box's smallest half size), a sphere by itself and anything else by its
bounding sphere. The cover contains the geom, so a clearance between covers is a lower
bound on the clearance between the geoms (by up to about twice ``inflate``); the answer
is checked on the model's own geometry (:mod:`planner.handover.cell`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from planner.kinematics import joint_frames
from planner.model import Robot

__all__ = ["INFLATE_M", "ArmSpheres", "arm_spheres", "pair_gaps", "self_gaps", "sphere_centres"]


@dataclass(frozen=True, eq=False)
class ArmSpheres:
    """An arm's collision spheres.

    Attributes:
        link: (K,) the chain frame each sphere is fixed to: -1 the base, 0..4 the frame of
            that joint (after its rotation).
        centre: (K, 3) the centres [m] in that frame.
        radius: (K,) the radii [m].
        geom: (K,) the model geom each sphere covers (its name).
        self_pairs: (P, 2) sphere index pairs of the arm itself that must stay apart: the
            spheres of geom pairs the one-arm planner checks for self-collision
            (:func:`planner.trajectory.build_scene`: not on one body or on neighbouring
            bodies, and apart at the zero pose).
    """

    link: np.ndarray
    centre: np.ndarray
    radius: np.ndarray
    geom: tuple[str, ...]
    self_pairs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=int))

    @property
    def moving(self) -> np.ndarray:
        """(K,) True for spheres that move with a joint."""
        return self.link >= 0


INFLATE_M = 0.008
"""How much wider than a capsule its covering spheres are [m]."""


def _cover_segment(
    p0: np.ndarray, p1: np.ndarray, r: float, inflate: float
) -> list[tuple[np.ndarray, float]]:
    R = r + inflate
    step = 2.0 * math.sqrt(R * R - r * r)  # spheres this far apart contain the capsule
    n = max(1, math.ceil(float(np.linalg.norm(p1 - p0)) / step))
    return [(p0 + (p1 - p0) * k / n, R) for k in range(n + 1)]


def _cover_box(half: np.ndarray, inflate: float) -> list[tuple[np.ndarray, float]]:
    counts = np.ones(3, dtype=int)
    limit = float(min(half)) + 2.0 * inflate
    while 0.5 * float(np.linalg.norm(2.0 * half / counts)) > limit:
        counts[int(np.argmax(2.0 * half / counts))] += 1
    cell = 2.0 * half / counts
    r = 0.5 * float(np.linalg.norm(cell))
    out = []
    for i in range(counts[0]):
        for j in range(counts[1]):
            for k in range(counts[2]):
                c = -half + cell * (np.array([i, j, k]) + 0.5)
                out.append((c, r))
    return out


def arm_spheres(robot: Robot, inflate: float = INFLATE_M) -> ArmSpheres:
    """The collision spheres of a robot, from its model's colliding geoms at the model's
    reference pose (joints outside the chain, such as the gripper, at their zero); each
    cover is at most about ``inflate`` [m] wider than its geom."""
    model = robot.model
    data = mujoco.MjData(model)
    q = np.clip(np.zeros(5), robot.lower, robot.upper)
    data.qpos[list(robot.chain.qpos_adr)] = q
    mujoco.mj_kinematics(model, data)
    F = joint_frames(robot.chain, q)  # base frame
    T_base_world = np.linalg.inv(robot.T_world_base)
    chain_bodies = [int(model.jnt_bodyid[model.joint(n).id]) for n in robot.joint_names]
    base_body = model.body(robot.base_frame).id

    def link_of(body: int) -> int | None:
        while True:
            if body in chain_bodies:
                return chain_bodies.index(body)
            if body == base_body:
                return -1
            if body == 0:
                return None
            body = int(model.body_parentid[body])

    links, centres, radii, names = [], [], [], []
    for g in range(model.ngeom):
        if not (model.geom_contype[g] or model.geom_conaffinity[g]):
            continue
        link = link_of(int(model.geom_bodyid[g]))
        if link is None:  # not on the arm (a floor, a scene object)
            continue
        T = np.eye(4)
        T[:3, :3] = data.geom_xmat[g].reshape(3, 3)
        T[:3, 3] = data.geom_xpos[g]
        T = T_base_world @ T
        if link >= 0:
            T = np.linalg.inv(F[link]) @ T
        size = model.geom_size[g]
        gtype = int(model.geom_type[g])
        if gtype in (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER)):
            r = float(size[0])
            local = _cover_segment(
                np.array([0, 0, -size[1]]), np.array([0, 0, size[1]]), r, inflate
            )
        elif gtype == int(mujoco.mjtGeom.mjGEOM_BOX):
            local = _cover_box(np.array(size[:3], dtype=float), inflate)
        elif gtype == int(mujoco.mjtGeom.mjGEOM_SPHERE):
            local = [(np.zeros(3), float(size[0]))]
        else:
            local = [(np.zeros(3), float(model.geom_rbound[g]))]
        name = model.geom(g).name or f"geom {g}"
        for c, r in local:
            links.append(link)
            centres.append(T[:3, :3] @ c + T[:3, 3])
            radii.append(r)
            names.append(name)
    from planner.trajectory import build_scene  # the one rule for self-collision pairs

    sm = build_scene(robot)
    eligible = {frozenset((sm.model.geom(a).name, sm.model.geom(b).name)) for a, b in sm.self_pairs}
    pairs = [
        (i, j)
        for i in range(len(names))
        for j in range(i + 1, len(names))
        if names[i] != names[j] and frozenset((names[i], names[j])) in eligible
    ]
    return ArmSpheres(
        np.array(links, dtype=int),
        np.array(centres, dtype=float),
        np.array(radii),
        tuple(names),
        np.array(pairs, dtype=int).reshape(-1, 2),
    )


def sphere_centres(spheres: ArmSpheres, frames: np.ndarray, T_world_base: np.ndarray) -> np.ndarray:
    """(N, K, 3) sphere centres [m] in the world for joint frames (N, 6, 4, 4) (base
    frame, :func:`planner.kinematics.joint_frames`) of an arm whose base is at
    ``T_world_base`` (4, 4)."""
    frames = np.asarray(frames, dtype=float)
    N = frames.shape[0]
    out = np.empty((N, len(spheres.link), 3))
    for link in np.unique(spheres.link):
        idx = np.flatnonzero(spheres.link == link)
        C = spheres.centre[idx]  # (k, 3)
        if link < 0:
            out[:, idx] = C
        else:
            F = frames[:, int(link)]
            R = np.ascontiguousarray(F[:, :3, :3]).reshape(3 * N, 3)  # one BLAS product
            out[:, idx] = (R @ C.T).reshape(N, 3, len(idx)).transpose(0, 2, 1) + F[:, None, :3, 3]
    flat = out.reshape(-1, 3) @ np.asarray(T_world_base)[:3, :3].T + np.asarray(T_world_base)[:3, 3]
    return flat.reshape(out.shape)


def pair_gaps(
    a: ArmSpheres, centres_a: np.ndarray, b: ArmSpheres, centres_b: np.ndarray
) -> np.ndarray:
    """(Ka, Kb) gaps [m] between the spheres of two arms (centre distance less both radii)
    from their centres (Ka, 3) and (Kb, 3) in one frame; pairs of two base spheres
    (neither moves) are +inf."""
    d = np.linalg.norm(centres_a[:, None, :] - centres_b[None, :, :], axis=2)
    gap = d - a.radius[:, None] - b.radius[None, :]
    gap[np.ix_(a.link < 0, b.link < 0)] = np.inf
    return gap


def self_gaps(spheres: ArmSpheres, centres: np.ndarray) -> np.ndarray:
    """(P,) gaps [m] of an arm's self pairs (:attr:`ArmSpheres.self_pairs`) from its sphere
    centres (K, 3)."""
    i, j = spheres.self_pairs[:, 0], spheres.self_pairs[:, 1]
    d = np.linalg.norm(centres[i] - centres[j], axis=1)
    return d - spheres.radius[i] - spheres.radius[j]
