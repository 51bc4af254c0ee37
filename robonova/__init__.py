"""robonova: the Hitec Robonova-I as software.

One K-K table (``robonova.robot.kk``) -> ``models/robonova.urdf`` -> Pinocchio
(``robonova.load``); the analytic IK (``robonova.ik``); margins (``robonova.margins``); the
parametrized walk and its optimiser (``robonova.planners``); the gait table
(``robonova.table``) and what it is worth (``robonova.verdict.summary``); the servo bus
(``robonova.servo``). SI units throughout. docs/ tells the model, the gait, the optimiser,
the file formats and the servo protocol.
"""

from . import joints
from .errors import (
    ConfigError,
    InvalidInput,
    LimitError,
    ModelError,
    OptimizationError,
    OutOfReach,
    ParameterError,
    PlanningError,
    RobonovaError,
    TableError,
    UnknownName,
    Unreachable,
)
from .kinematics import ik, margins
from .robot import URDF_PATH, Robot, load

#: the 18 joints in the order of every joint array (``robonova.joints.NAMES``)
JOINT_NAMES = joints.NAMES

__version__ = "0.2.0"

__all__ = [
    "ConfigError",
    "InvalidInput",
    "JOINT_NAMES",
    "LimitError",
    "ModelError",
    "OptimizationError",
    "OutOfReach",
    "ParameterError",
    "PlanningError",
    "Robot",
    "RobonovaError",
    "TableError",
    "URDF_PATH",
    "UnknownName",
    "Unreachable",
    "ik",
    "joints",
    "load",
    "margins",
]
