"""2D simulator: worlds, robots, sensors with ground truth; writes real ROS 2 MCAP logs.

``simulate(get_world("office"), SimConfig(), seed=1, sink=Ros2McapWriter("sim.mcap"))``.
"""

from surveyor.sim.config import SimConfig
from surveyor.sim.simulate import SimResult, simulate
from surveyor.sim.worlds import World, get_world, list_worlds

__all__ = ["SimConfig", "SimResult", "World", "get_world", "list_worlds", "simulate"]
