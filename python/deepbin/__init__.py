"""deepbin from Python: the bin-picking simulator (ODE), the grasp planner (FCL) and the
renderer (OSMesa) in process, as the Gymnasium environment ``deepbin/BinPicking-v0``
(``deepbin.envs.BinPickingEnv``), with the baseline policies (``deepbin.policies``) and the LCM
message types of a run's log (``deepbin.lcmtypes``). See docs/python.md."""

from deepbin._core import CatalogError, ConfigError, RenderError
from deepbin._core import InvalidAction as SimulatorInvalidAction
from deepbin.envs import BinPickingEnv, InvalidActionError

import gymnasium as _gymnasium

__version__ = "0.1.0"
ENV_ID = "deepbin/BinPicking-v0"

if ENV_ID not in _gymnasium.registry:
    _gymnasium.register(id=ENV_ID, entry_point="deepbin.envs:BinPickingEnv")

__all__ = ["BinPickingEnv", "InvalidActionError", "ConfigError", "CatalogError", "RenderError",
           "SimulatorInvalidAction", "ENV_ID"]
