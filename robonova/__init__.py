"""robonova: the Hitec Robonova-I as software.

One K-K table (``robonova.model.kk``) -> ``models/robonova.urdf`` -> Pinocchio
(``robonova.load``); the analytic IK (``robonova.ik``); margins (``robonova.margins``); the
parametrized walk and its optimiser (``robonova.planners``); the gait table
(``robonova.table``) and what it is worth (``robonova.summary``); the servo bus
(``robonova.servo``). SI units throughout. docs/ tells the model, the gait, the optimiser,
the file formats and the servo protocol.
"""

from pathlib import Path as _Path

# From a source checkout's root (on sys.path as the current directory: `python -m robonova`
# there), this package is robonova/ alone; installed, it also holds planners/
# (robonova.planners) and models/ (robonova.models), which sit beside it in the checkout.
_checkout = _Path(__file__).resolve().parent.parent
if (_checkout / "planners" / "__init__.py").is_file() and (_checkout / "models" / "robonova.urdf").is_file():
    __path__.append(str(_checkout))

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
from .model import URDF_PATH, Robot, load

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
