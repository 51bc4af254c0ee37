"""The Robonova-I as a MuJoCo model, built with ``mujoco.MjSpec`` from the URDF text.

The URDF (the shipped one or a user's) is read as it is, never edited; everything the
simulator adds is done on the spec:

- static links are kept (``compiler.fusestatic`` off), so the ``l_sole``/``r_sole`` bodies
  exist and their frames are the gait table's sole frames;
- a free joint on ``torso`` (the URDF's root link, the table's base frame);
- a ground plane at z = 0;
- one position actuator per joint, ``JOINT_NAMES`` order, from the ``Servo`` record of
  ``robot.toml``: ``kp`` = position gain, ``forcerange`` = ± stall torque at the supply
  voltage. The joint gets ``damping`` = stall torque / no-load speed (the torque-speed
  line: with the drive saturated, net torque falls to zero at the no-load speed),
  ``armature`` = rotor inertia × gear ratio², ``frictionloss`` = the gear train's friction;
- MuJoCo's URDF importer turns each joint's ``effort`` into a joint-level actuator force
  limit (``actfrcrange``). That limit is **lifted** here: the actuator's ``forcerange`` is
  the one clamp, so a run that draws a higher supply voltage is not silently held to the
  URDF's 6 V figure (at the nominal voltage both figures are the same stall torque);
- only the sole plates (``l_sole_plate``, ``r_sole_plate``) touch the floor; every other
  collision is off (the verdict stops at a fall, before any other link would touch).

All the choices are one frozen ``SimParams``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Any

import numpy as np

from .. import optional
from ..errors import InvalidInput, ModelError
from ..joints import NAMES as JOINT_NAMES
from ..robot import URDF_PATH
from ..robot import robot_data as _rd

SOLE_BODIES = {"left": "l_sole", "right": "r_sole"}
SOLE_GEOMS = {"left": "l_sole_plate", "right": "r_sole_plate"}
FLOOR = "floor"
CONES = ("pyramidal", "elliptic")
INTEGRATORS = ("euler", "implicit", "implicitfast", "rk4")


@dataclass(frozen=True)
class SimParams:
    """Every modelling choice of a simulated run. SI units.

    timestep        1 ms: the stiffest loop (kp = 10..20 N·m/rad on the lightest link plus
                    the 0.48 g·m² armature) has a period of ~40 ms; contacts need
                    timestep <= solref[0] / 2. Halving it does not change the verdicts
                    (tests/test_sim.py).
    integrator      implicitfast: the joint damping (back-EMF) is integrated implicitly.
    cone            elliptic (isotropic Coulomb friction); ``pyramidal`` is MuJoCo's default.
    impratio        1: MuJoCo's default ratio of frictional to normal impedance.
    friction        0.9 sliding friction of sole on floor (both geoms carry it).
    solref          (time constant 10 ms, damping ratio 1): a stiff but stable contact;
                    the robot (15.8 N) sinks ~0.2 mm into the floor.
    solimp          MuJoCo's defaults (0.9, 0.95, 1 mm, 0.5, 2).
    torso_mass_scale  multiplies the torso link's mass and inertia (robustness: ±20 %).
    position_gain   N·m/rad; None: the servo record's ``position_gain``.
    voltage         V; None: the servo record's supply ``voltage``. The stall torque
                    (actuator clamp) and the back-EMF damping follow it.
    latency         s added to the arrival of every servo command (bus, servo firmware),
                    on top of the servo record's own ``latency`` (robot.toml, identified).
    settle_time     s holding the first row before the table plays.
    hold_time       s holding the last row after it.
    """

    timestep: float = 0.001
    integrator: str = "implicitfast"
    cone: str = "elliptic"
    impratio: float = 1.0
    friction: float = 0.9
    solref: tuple[float, float] = (0.01, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    torso_mass_scale: float = 1.0
    position_gain: float | None = None
    voltage: float | None = None
    latency: float = 0.0
    settle_time: float = 1.0
    hold_time: float = 1.0

    def __post_init__(self):
        self._check_types()
        if not 0 < self.timestep <= 0.001:
            raise InvalidInput(f"timestep = {self.timestep} s: must be in (0, 0.001] s")
        if self.integrator not in INTEGRATORS:
            raise InvalidInput(f"integrator {self.integrator!r}: one of {', '.join(INTEGRATORS)}")
        if self.cone not in CONES:
            raise InvalidInput(f"cone {self.cone!r}: one of {', '.join(CONES)}")
        if not self.solref[0] >= 2 * self.timestep:
            raise InvalidInput(f"solref time constant {self.solref[0]} s must be >= 2 x timestep "
                               f"({2 * self.timestep} s)")
        for name in ("impratio", "friction", "torso_mass_scale"):
            if not getattr(self, name) > 0:
                raise InvalidInput(f"{name} = {getattr(self, name)} must be > 0")
        if self.position_gain is not None and not self.position_gain > 0:
            raise InvalidInput(f"position_gain = {self.position_gain} N·m/rad must be > 0")
        if not self.latency >= 0:
            raise InvalidInput(f"latency = {self.latency} s must be >= 0")
        if not (self.settle_time >= 0 and self.hold_time >= 0):
            raise InvalidInput(f"settle_time {self.settle_time} s and hold_time {self.hold_time} s must be >= 0")

    def _check_types(self) -> None:
        """Every figure a finite number (the optional ones None too), the tuples of their length:
        an ``InvalidInput`` naming the field, not a TypeError from a comparison."""
        def number(v) -> bool:
            try:
                return (isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)
                        and bool(np.isfinite(v)))
            except OverflowError:
                return False

        for name, value in self.__dict__.items():
            if name in ("integrator", "cone") or (name in ("position_gain", "voltage") and value is None):
                continue
            if name in ("solref", "solimp"):
                n = 2 if name == "solref" else 5
                if not isinstance(value, (tuple, list)) or len(value) != n or not all(number(v) for v in value):
                    raise InvalidInput(f"SimParams {name} must be {n} finite numbers, not {value!r}")
            elif not number(value):
                raise InvalidInput(f"SimParams {name} must be a finite number, not {value!r}")

    def replace(self, **changes) -> SimParams:
        return replace(self, **changes)

    def as_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class ServoFigures:
    """The actuator figures of one run (from the servo record at the run's voltage)."""

    kp: float  # N·m/rad
    stall: float  # N·m, the actuator clamp
    damping: float  # N·m·s/rad
    armature: float  # kg·m²
    friction_loss: float  # N·m
    voltage: float  # V
    latency: float = 0.0  # s: the servo record's dead time, added to every command's arrival


def servo_figures(servo, params: SimParams) -> ServoFigures:
    v = servo.voltage if params.voltage is None else float(params.voltage)
    lo, hi = servo.voltage_range
    if not lo - 1e-9 <= v <= hi + 1e-9:
        raise InvalidInput(f"voltage = {v} V is outside the servo's voltage_range {servo.voltage_range}")
    kp = servo.position_gain if params.position_gain is None else float(params.position_gain)
    return ServoFigures(kp, servo.stall_torque(v), servo.back_emf_damping(v), servo.armature,
                        servo.friction_loss, v, float(getattr(servo, "latency", 0.0)))


@dataclass
class SimModel:
    """A compiled model and the indices the player and the metrics need."""

    model: Any  # mujoco.MjModel
    params: SimParams
    servo: ServoFigures
    qpos_adr: np.ndarray  # (18,) qpos index of each joint, JOINT_NAMES order
    dof_adr: np.ndarray  # (18,)
    torso: int  # body id
    sole_body: dict  # side -> body id
    sole_geom: dict  # side -> geom id
    floor: int  # geom id
    mass: float  # kg
    robot_data: Any = None  # RobotData: the servo and bus figures (the line the commands arrive on)

    @property
    def force_limit(self) -> np.ndarray:
        return np.abs(self.model.actuator_forcerange[:, 1])


def _enum(mujoco, kind, name):
    return getattr(getattr(mujoco, kind), f"mj{'CONE' if kind == 'mjtCone' else 'INT'}_{name.upper()}")


def build(urdf_text: str | None = None, params: SimParams | None = None, servo=None,
          robot_data=None) -> SimModel:
    """Compile the MuJoCo model of ``urdf_text`` (default: the shipped URDF). The servo and
    bus figures are ``robot_data``'s (a ``RobotData`` or a path; default the shipped ones);
    ``servo`` replaces its servo model."""
    mujoco = optional.load("mujoco")


    params = params or SimParams()
    data = _rd.load(robot_data)
    servo = servo or data.servo
    text = urdf_text if urdf_text is not None else _shipped_urdf()
    fig = servo_figures(servo, params)
    try:
        spec = mujoco.MjSpec.from_string(text)
    except Exception as e:  # mujoco raises ValueError for parse errors
        raise ModelError(f"MuJoCo cannot read the URDF ({str(e).splitlines()[0]})") from e
    spec.compiler.fusestatic = False
    opt = spec.option
    opt.timestep = params.timestep
    opt.integrator = int(_enum(mujoco, "mjtIntegrator", params.integrator))
    opt.cone = int(_enum(mujoco, "mjtCone", params.cone))
    opt.impratio = params.impratio

    names = {b.name for b in spec.bodies}
    need = {"torso", *SOLE_BODIES.values()}
    if not need <= names:
        raise ModelError(f"the URDF has no link {', '.join(sorted(need - names))}")
    torso = spec.body("torso")
    torso.add_freejoint(name="base")
    if params.torso_mass_scale != 1.0:
        torso.mass *= params.torso_mass_scale
        torso.inertia = np.asarray(torso.inertia) * params.torso_mass_scale
        torso.fullinertia = np.asarray(torso.fullinertia) * params.torso_mass_scale

    for g in spec.geoms:
        g.contype, g.conaffinity = 0, 0
    for gname in SOLE_GEOMS.values():
        g = spec.geom(gname)
        if g is None:
            raise ModelError(f"the URDF has no collision geometry named {gname!r} (the sole plate)")
        g.contype, g.conaffinity = 1, 0
        g.condim = 3
        g.friction = [params.friction, 0.005, 0.0001]
        g.solref, g.solimp = list(params.solref), list(params.solimp)
    floor = spec.worldbody.add_geom(name=FLOOR, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.05])
    floor.contype, floor.conaffinity, floor.condim = 0, 1, 3
    floor.friction = [params.friction, 0.005, 0.0001]
    floor.solref, floor.solimp = list(params.solref), list(params.solimp)

    for name in JOINT_NAMES:
        j = spec.joint(name)
        if j is None:
            raise ModelError(f"the URDF has no joint named {name!r}; regenerate it with `robonova urdf`")
        j.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE  # lifted: the actuator clamps (see above)
        j.damping = [fig.damping, 0.0, 0.0]
        j.armature = fig.armature
        j.frictionloss = fig.friction_loss
        a = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_position(kp=fig.kp)
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = [-fig.stall, fig.stall]
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    try:
        model = spec.compile()
    except Exception as e:
        raise ModelError(f"MuJoCo cannot compile the model ({str(e).splitlines()[0]})") from e

    def jid(name):
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)

    ids = [jid(n) for n in JOINT_NAMES]
    return SimModel(
        model=model, params=params, servo=fig,
        qpos_adr=np.array([model.jnt_qposadr[i] for i in ids]),
        dof_adr=np.array([model.jnt_dofadr[i] for i in ids]),
        torso=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "torso"),
        sole_body={s: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b) for s, b in SOLE_BODIES.items()},
        sole_geom={s: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, g) for s, g in SOLE_GEOMS.items()},
        floor=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, FLOOR),
        mass=float(model.body_subtreemass[0]), robot_data=data,
    )


@lru_cache(maxsize=1)
def _shipped_urdf() -> str:
    return URDF_PATH.read_text() if hasattr(URDF_PATH, "read_text") else open(URDF_PATH).read()


def sole_corners(sm: SimModel, data, side: str) -> np.ndarray:
    """The 8 corners (world, m) of a sole plate box at the current kinematics."""
    g = sm.sole_geom[side]
    half = sm.model.geom_size[g]
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    R = data.geom_xmat[g].reshape(3, 3)
    return data.geom_xpos[g] + (signs * half) @ R.T


def place(sm: SimModel, data, joints, base_xy=(0.0, 0.0), base_z: float | None = None, yaw: float = 0.0) -> float:
    """Set qpos: the upright torso at ``base_xy`` turned by ``yaw`` (rad), the joints, the free
    joint's height such that the lowest sole-plate corner just touches z = 0. Returns that height (m)."""
    mujoco = optional.load("mujoco")

    q = data.qpos
    q[:] = 0.0
    q[0:2] = base_xy
    q[2] = 0.0 if base_z is None else base_z
    q[3:7] = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))  # (w, x, y, z)
    q[sm.qpos_adr] = joints
    data.qvel[:] = 0.0
    mujoco.mj_kinematics(sm.model, data)
    low = min(sole_corners(sm, data, s)[:, 2].min() for s in SOLE_GEOMS)
    q[2] -= low
    mujoco.mj_kinematics(sm.model, data)
    return float(q[2])
