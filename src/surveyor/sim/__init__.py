"""2D and 3D simulators: worlds, robots, sensors with ground truth; write real ROS 2 MCAP logs.

Worlds and their routes, the simulators' configurations, ``simulate`` and ``simulate3d`` with
their results, and the true occupancy of a 3D world.

``simulate(get_world("office"), SimConfig(), seed=1, sink=Ros2McapWriter("sim.mcap"))``;
``simulate3d(get_terrain_world("terrain"), Sim3dConfig(), seed=1, sink=writer)``.
"""

from surveyor.core.lazy_exports import attach as _attach

_EXPORTS = {
    "SimConfig": "config",
    "MessageSink": "simulate",
    "SimResult": "simulate",
    "simulate": "simulate",
    "World": "worlds",
    "get_world": "worlds",
    "list_worlds": "worlds",
    "Sim3dConfig": "config3d",
    "Sim3dResult": "simulate3d",
    "simulate3d": "simulate3d",
    "TerrainWorld": "terrain_world",
    "get_terrain_world": "terrain_layout",
    "list_terrain_worlds": "terrain_layout",
    "surface_voxels": "occupancy3d",
    "voxel_keys": "occupancy3d",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = _attach(__name__, _EXPORTS)
