"""The robot as a Pinocchio model: FK, CoM, Jacobians, dynamics, sole rectangles.

``load()`` builds a ``Robot`` from ``models/robonova.urdf`` (installed as the package
``robonova.models``: ``robonova.URDF_PATH``). Joint values are always given in the contract
order ``robonova.joints.NAMES`` (the thesis's variables, rad); the ``Robot`` maps them to
Pinocchio's own order. With ``free_flyer=True`` the torso floats: the base pose comes first.
"""

from __future__ import annotations

import hashlib
import threading
import xml.etree.ElementTree as ET
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .. import joints, optional
from ..errors import InvalidInput, ModelError, UnknownName
from ..files import as_path, read_text
from . import kk, robot_data

URDF_PATH = Path(str(resources.files("robonova.models").joinpath("robonova.urdf")))
JOINT_NAMES: tuple[str, ...] = joints.NAMES
SOLE_FRAMES = {"left": "l_sole", "right": "r_sole"}
GRAVITY = 9.81


def _pin():
    return optional.load("pinocchio")


@dataclass
class Robot:
    """A Pinocchio model and data of the Robonova-I, addressed by joint names."""

    model: Any  # pinocchio.Model
    data: Any  # pinocchio.Data
    urdf_path: Path
    urdf_text: str
    free_flyer: bool
    joint_names: tuple[str, ...] = JOINT_NAMES
    #: the robot data (robot.toml, or a user's file over it): the servo and bus figures every
    #: layer above takes from the robot (None: the shipped figures)
    robot_data: Any = None
    _qidx: np.ndarray = field(init=False, repr=False)
    _vidx: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        self.robot_data = robot_data.load(self.robot_data)
        m = self.model
        missing = [j for j in self.joint_names if not m.existJointName(j)]
        if missing:
            raise ModelError(f"{self.urdf_path}: no joint named {', '.join(missing)}; "
                             "regenerate it with `robonova urdf`")
        self._qidx = np.array([m.joints[m.getJointId(j)].idx_q for j in self.joint_names])
        self._vidx = np.array([m.joints[m.getJointId(j)].idx_v for j in self.joint_names])

    # --- model facts --------------------------------------------------------------------

    @cached_property
    def hash(self) -> str:
        """sha256 of the URDF text (recorded in gait tables)."""
        return hashlib.sha256(self.urdf_text.encode()).hexdigest()

    @property
    def servo(self):
        """The servo model of the robot data (``robot_data.Servo``)."""
        return self.robot_data.servo

    @property
    def bus(self):
        """The bus line of the robot data (``robot_data.Bus``)."""
        return self.robot_data.bus

    def with_data(self, robot_data) -> Robot:
        """The same model with other robot data (a path or a ``RobotData``; None: shipped)."""
        from dataclasses import replace

        return replace(self, robot_data=robot_data)

    @property
    def lower(self) -> np.ndarray:
        return np.asarray(self.model.lowerPositionLimit)[self._qidx]

    @property
    def upper(self) -> np.ndarray:
        return np.asarray(self.model.upperPositionLimit)[self._qidx]

    @property
    def velocity_limit(self) -> np.ndarray:
        return np.asarray(self.model.velocityLimit)[self._vidx]

    @property
    def effort_limit(self) -> np.ndarray:
        return np.asarray(self.model.effortLimit)[self._vidx]

    @property
    def mass(self) -> float:
        return float(sum(I.mass for I in self.model.inertias))

    def limits(self) -> dict[str, tuple[float, float]]:
        return {j: (float(lo), float(hi)) for j, lo, hi in zip(self.joint_names, self.lower, self.upper)}

    def frame_id(self, frame: str) -> int:
        if not isinstance(frame, str) or not self.model.existFrame(frame):
            raise UnknownName(f"no frame named {frame!r} in {self.urdf_path}")
        return self.model.getFrameId(frame)

    # --- configurations -----------------------------------------------------------------

    def q(self, joints, base_position=None, base_yaw=None) -> np.ndarray:
        """Pinocchio configuration(s) from joint values in contract order, shape (..., 18).

        With a free-flyer, ``base_position`` (..., 3) places the upright torso in the world,
        turned by ``base_yaw`` (rad, (...,); default 0) about the vertical.
        """
        joints = _numbers(joints, "joint values", len(self.joint_names))
        q = np.zeros(joints.shape[:-1] + (self.model.nq,))
        q[..., self._qidx] = joints
        if self.free_flyer:
            q[..., 6] = 1.0  # identity quaternion (x, y, z, w)
            if base_position is not None:
                b = _numbers(base_position, "base_position", 3)
                try:
                    q[..., :3] = b
                except ValueError:
                    raise InvalidInput(f"base_position of shape {b.shape} does not match joint values of shape "
                                       f"{joints.shape}") from None
            if base_yaw is not None:
                half = np.asarray(base_yaw, dtype=float) / 2
                q[..., 5], q[..., 6] = np.sin(half), np.cos(half)
        return q

    def v(self, joint_velocities, base_velocity=None, base_angular=None) -> np.ndarray:
        """Pinocchio velocities (or accelerations) from joint rates; the torso upright (its
        LOCAL axes the world's, or those of a frame turned with it: ``motion.yaw_frame``),
        ``base_angular`` its angular velocity (or acceleration), default 0."""
        dq = _numbers(joint_velocities, "joint velocities", len(self.joint_names))
        v = np.zeros(dq.shape[:-1] + (self.model.nv,))
        v[..., self._vidx] = dq
        if self.free_flyer and base_velocity is not None:
            v[..., :3] = base_velocity  # LOCAL = world axes for an upright torso
        if self.free_flyer and base_angular is not None:
            v[..., 3:6] = base_angular
        return v

    def joints_of(self, q) -> np.ndarray:
        """Joint values in contract order from Pinocchio configuration(s)."""
        return np.asarray(q)[..., self._qidx]

    # --- kinematics ---------------------------------------------------------------------

    def frame_placement(self, joints, frame: str, base_position=None) -> np.ndarray:
        """^{world}T_{frame} (4x4; (N, 4, 4) for N configurations). World = torso if fixed."""
        pin = _pin()
        fid = self.frame_id(frame)
        qs = np.atleast_2d(self.q(joints, base_position))
        out = np.empty((len(qs), 4, 4))
        for i, q in enumerate(qs):
            pin.framesForwardKinematics(self.model, self.data, q)
            out[i] = self.data.oMf[fid].homogeneous
        return out[0] if np.ndim(joints) == 1 else out

    def com(self, joints, base_position=None) -> np.ndarray:
        """Centre of mass (m, world or torso frame), shape (3,) or (N, 3)."""
        pin = _pin()
        qs = np.atleast_2d(self.q(joints, base_position))
        out = np.array([pin.centerOfMass(self.model, self.data, q) for q in qs])
        m0, c0 = self._root_inertia()
        if m0:  # a fixed torso: Pinocchio leaves the root link's own mass out of the CoM
            rest = self.mass - m0
            out = (rest * out + m0 * c0) / self.mass
        return out[0] if np.ndim(joints) == 1 else out

    def com_jacobian(self, joints) -> np.ndarray:
        """d com / d q_joints (3 x 18), contract order."""
        pin = _pin()
        J = np.asarray(pin.jacobianCenterOfMass(self.model, self.data, self.q(_one(joints))))[:, self._vidx]
        m0, _ = self._root_inertia()
        return J * (self.mass - m0) / self.mass

    def _root_inertia(self):
        """(mass, CoM) of the fixed root link (the torso of a fixed-base model), else (0, 0)."""
        if self.free_flyer:
            return 0.0, np.zeros(3)
        I0 = self.model.inertias[0]
        return float(I0.mass), np.asarray(I0.lever)

    def frame_jacobian(self, joints, frame: str) -> np.ndarray:
        """6 x 18 geometric Jacobian of ``frame`` (LOCAL_WORLD_ALIGNED: linear rows first)."""
        pin = _pin()
        q = self.q(_one(joints))
        fid = self.frame_id(frame)
        J = pin.computeFrameJacobian(self.model, self.data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return np.asarray(J)[:, self._vidx]

    # --- dynamics -----------------------------------------------------------------------

    def centroidal_rate(self, joints, dq, ddq, base_position, base_velocity, base_acceleration,
                        base_angular_velocity=None, base_angular_acceleration=None):
        """CoM (N, 3) and the rate of centroidal momentum (N, 6: linear, angular about the CoM).

        Needs a free-flyer robot. Inputs are sample arrays (N, ...) of an upright torso (in the
        world, or in a frame turned with it, ``motion.yaw_frame``: then the base's acceleration is
        the frame's ``spatial`` one and its angular rates are given).
        """
        if not self.free_flyer:
            raise ModelError("centroidal dynamics need a free-flyer robot: load(free_flyer=True)")
        pin = _pin()
        q = np.atleast_2d(self.q(joints, base_position))
        v = np.atleast_2d(self.v(dq, base_velocity, base_angular_velocity))
        a = np.atleast_2d(self.v(ddq, base_acceleration, base_angular_acceleration))
        com = np.empty((len(q), 3))
        dh = np.empty((len(q), 6))
        for i in range(len(q)):
            pin.computeCentroidalMomentumTimeVariation(self.model, self.data, q[i], v[i], a[i])
            com[i] = self.data.com[0]
            dh[i] = self.data.dhg.vector
        return com, dh

    # --- feet ---------------------------------------------------------------------------

    def sole_rectangle(self, side: str) -> np.ndarray:
        """Corners (4, 2) of the foot's support rectangle in its sole frame (x fwd, y left), m.

        Read from the URDF: the bottom face of the foot link's box collision geometry,
        which must lie in the sole plane.
        """
        if side not in SOLE_FRAMES:
            raise UnknownName(f"side must be 'left' or 'right', not {side!r}")
        return self._sole_rectangles[side].copy()

    @cached_property
    def _sole_rectangles(self) -> dict:
        return _sole_rectangles(self.urdf_text, str(self.urdf_path))


def _numbers(values, what: str, n: int) -> np.ndarray:
    """``values`` as finite floats of shape (n,) or (N, n), else an ``InvalidInput`` naming them."""
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(f"{what} must be numbers of shape ({n},) or (N, {n})") from None
    if a.ndim not in (1, 2) or a.shape[-1] != n:
        raise InvalidInput(f"expected {n} {what} (shape ({n},) or (N, {n})), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        i = int(np.argmin(np.isfinite(a).ravel()))
        raise InvalidInput(f"{what} must be finite numbers: {a.ravel()[i]} at index {i}")
    return a


def _one(joints) -> np.ndarray:
    """One configuration's joint values (18,): the Jacobians take one at a time."""
    a = np.asarray(joints, dtype=object)
    if a.ndim != 1:
        raise InvalidInput(f"expected one configuration of {len(JOINT_NAMES)} joint values, got shape {a.shape}")
    return joints


def _sole_rectangles(urdf_text: str, where: str) -> dict[str, np.ndarray]:
    try:
        return _read_sole_rectangles(urdf_text, where)
    except ET.ParseError as e:
        raise ModelError(f"{where}: not valid XML ({e})") from None
    except (ValueError, IndexError) as e:  # a size or origin that is not three numbers
        raise ModelError(f"{where}: a foot's sole plate box has a bad size or origin ({e})") from None


def _read_sole_rectangles(urdf_text: str, where: str) -> dict[str, np.ndarray]:
    root = ET.fromstring(urdf_text)
    out = {}
    for side, p in (("left", "l"), ("right", "r")):
        link = root.find(f"link[@name='{p}_foot']")
        box = None if link is None else link.find("collision/geometry/box")
        if link is None or box is None or box.get("size") is None:
            raise ModelError(f"{where}: link {p}_foot has no box collision geometry (the sole plate)")
        origin = link.find("collision/origin")
        xyz = np.array([float(v) for v in ("0 0 0" if origin is None else origin.get("xyz", "0 0 0")).split()])
        rpy = [float(v) for v in ("0 0 0" if origin is None else origin.get("rpy", "0 0 0")).split()]
        if any(abs(a) > 1e-12 for a in rpy):
            raise ModelError(f"{where}: {p}_foot's sole plate box must not be rotated (rpy = {rpy})")
        size = np.array([float(v) for v in str(box.get("size")).split()])
        T_foot_sole = kk.joint_transform(kk.rows("leg", side)[-1])
        signs = np.array([(sx, sy, sz) for sx in (1, -1) for sy in (1, -1) for sz in (1, -1)], dtype=float)
        c_foot = xyz + 0.5 * size * signs
        corners = (c_foot - T_foot_sole[:3, 3]) @ T_foot_sole[:3, :3]  # in the sole frame
        bottom = corners[np.abs(corners[:, 2]) < 1e-9]
        if len(bottom) != 4:
            raise ModelError(f"{where}: the bottom face of {p}_foot's sole plate is not in the sole plane "
                             f"(lowest corner at z = {corners[:, 2].min():.4f} m in {p}_sole)")
        # counter-clockwise
        ang = np.arctan2(bottom[:, 1] - bottom[:, 1].mean(), bottom[:, 0] - bottom[:, 0].mean())
        out[side] = bottom[np.argsort(ang), :2]
    return out


def load(urdf_path=None, free_flyer: bool = False, robot_data=None) -> Robot:
    """The Robonova-I model from ``urdf_path`` (default: the shipped URDF), carrying the robot
    data ``robot_data`` (a partial robot.toml over the shipped one, or a ``RobotData``;
    default: the shipped figures)."""

    if isinstance(free_flyer, str) or not isinstance(free_flyer, bool):
        raise InvalidInput(f"free_flyer must be True or False, not {free_flyer!r}")
    path = as_path(URDF_PATH if urdf_path is None else urdf_path, "urdf_path")
    text = read_text(path, limit=16 * 2**20, error=lambda p, reason: ModelError(f"{p}: {reason}"))
    return from_text(text, free_flyer, path, robot_data)


_STDERR_LOCK = threading.Lock()  # one redirection at a time: two threads' would restore /dev/null


@contextmanager
def _quiet_stderr():
    """File descriptor 2 sent to /dev/null meanwhile (what C++ code writes there, not Python's
    sys.stderr); left as it is where it cannot be redirected."""
    import os
    import sys

    with _STDERR_LOCK:
        try:
            sys.stderr.flush()
            saved = os.dup(2)
        except (OSError, ValueError):
            yield
            return
        try:
            null = os.open(os.devnull, os.O_WRONLY)
            try:
                os.dup2(null, 2)
            finally:
                os.close(null)
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)


def from_text(text: str, free_flyer: bool = False, path=None, robot_data=None) -> Robot:
    """The model of a URDF given as text (``path``: where it came from, for messages and the
    preview's geometry; default: the shipped file if the text is its)."""
    pin = _pin()
    where = Path(path) if path is not None else URDF_PATH
    try:
        with _quiet_stderr():  # urdfdom prints its own parse errors on fd 2: the message below says it once
            if free_flyer:
                model = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
            else:
                model = pin.buildModelFromXML(text)
    except (RuntimeError, ValueError) as e:
        raise ModelError(f"{where}: Pinocchio cannot read it ({e})") from e
    return Robot(model, model.createData(), where, text, free_flyer, robot_data=robot_data)
