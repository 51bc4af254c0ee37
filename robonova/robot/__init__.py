"""The robot model: the K-K table (``kk``), the data files (``robot_data``, ``masses``,
``calibration``), joint limits (``limits``), the URDF written from them (``urdf_writer``) and
the Pinocchio robot read from it (``robot``). See docs/model.md."""

from .robot import GRAVITY, URDF_PATH, Robot, load

__all__ = ["GRAVITY", "URDF_PATH", "Robot", "load"]
