"""2D simulator: worlds, robots, sensors with ground truth; writes real ROS 2 MCAP logs.

Worlds and their routes, the simulator's configuration, and ``simulate`` with its result.

``simulate(get_world("office"), SimConfig(), seed=1, sink=Ros2McapWriter("sim.mcap"))``.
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
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = _attach(__name__, _EXPORTS)
