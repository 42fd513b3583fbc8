"""ambient: diffusion motion planning trained on a little high-quality data and a lot
of cheap data, from Python.

Scenes (the 2-D maze in metres, the 7-DoF Panda arm in radians), batched forward
kinematics and collision checks on numpy arrays, the native classical planners and
trajectory optimisation, dataset folders, diffusion planners trained with ``ambient
train``, the evaluation's metrics, and shard-level dataset generation that
``python -m ambient.ray`` scales out on Ray. Everything is a thin layer over the Rust
crates: the same seeds give the same results as the ``ambient`` CLI.

>>> import ambient
>>> scene = ambient.ArmScene.default_shelf()
>>> q = scene.home
>>> scene.is_free(q).tolist(), scene.fk(q).shape[-2:]
([True], (4, 4))
"""

from ambient._ambient import (
    AmbientError,
    ArmScene,
    Dataset,
    DiffusionPlanner,
    GenerationJob,
    Maze,
    Sweep,
    __version__,
    best_of_n,
    check_plan,
    evaluate,
    load_scene,
    rrt,
    rrt_connect,
    shortcut,
    smoothness,
    success_interval,
    time_parameterize,
    trajopt,
)

__all__ = [
    "AmbientError",
    "ArmScene",
    "Dataset",
    "DiffusionPlanner",
    "GenerationJob",
    "Maze",
    "Sweep",
    "__version__",
    "best_of_n",
    "check_plan",
    "evaluate",
    "load_scene",
    "rrt",
    "rrt_connect",
    "shortcut",
    "smoothness",
    "success_interval",
    "time_parameterize",
    "trajopt",
]
