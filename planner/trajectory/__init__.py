"""Approach trajectories: scene assembly in MuJoCo, planning with mink, replay, export."""

from .assembly import SceneModel, build_scene
from .errors import NoProgressError, ObstacleError, OutputExistsError, UnreachablePoseError
from .scene import Obstacle, Scene, Table

__all__ = [
    "NoProgressError",
    "Obstacle",
    "ObstacleError",
    "OutputExistsError",
    "Scene",
    "SceneModel",
    "Table",
    "UnreachablePoseError",
    "build_scene",
]
