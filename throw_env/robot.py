"""The robot model: what a real arm does differently from the commanded movement.

A :class:`RobotModel` is data: named imperfections, each with its unit and a typical value,
each switched off alone by setting it to zero (:meth:`RobotModel.without`). Two kinds:

- **systematic** effects belong to a robot *instance* (:meth:`RobotModel.instance`, seeded by
  ``robot_seed``): fixed and repeatable, as a real robot is. The simulated plant differs from
  the controller's dynamic model (link masses, centres of mass and inertias off by a few
  percent; viscous and Coulomb joint friction and rotor inertia the controller does not know),
  the motors follow the commanded torque with a first-order lag after a transport delay of
  whole servo cycles, and the hand opens a fixed mean delay after the commanded release;
- **random** effects are drawn per throw from the caller's generator (the env's
  ``np_random``): the release delay's jitter, a small random error of the ball's release
  velocity, joint position and velocity noise in the feedback, and the noise of the observed
  basket position (perception).

:data:`PRESETS` holds ``"ideal"`` (no imperfection: today's arm bit for bit, the default
everywhere) and ``"realistic"`` (calibrated to the paper's robot line; ``docs/robot.md`` says
how). Typical values and their sources are in each field's docstring.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass, field

import mujoco
import numpy as np

from throw_env.servo import NO_NOISE, release_steps

__all__ = [
    "PRESETS",
    "RANDOM_EFFECTS",
    "RANDOM_SCALE",
    "REALISTIC_TYPICAL",
    "SYSTEMATIC_EFFECTS",
    "RobotInstance",
    "RobotModel",
    "ThrowNoise",
    "get_robot",
]

JOINT_SCALE = np.array([1.0, 1.0, 0.6, 0.6, 0.3, 0.3, 0.3])
"""Relative size of each joint's friction and rotor inertia, shoulder to wrist (the proximal
joints carry larger motors and gears)."""

MAX_BODIES = 16
"""Bodies of the plant an instance perturbs at most (the world and the arm's links)."""

SPREAD = 0.5
"""Relative spread of one instance's friction and rotor inertia around the typical value: each
joint's value is drawn uniformly in [1 - SPREAD, 1 + SPREAD] times it."""


@dataclass(frozen=True)
class RobotModel:
    """A robot's imperfections (SI units; 0 switches an effect off).

    Systematic (per instance, drawn once from ``robot_seed``):

    Attributes:
        name: the preset's name (or ``"custom"``).
        mass_error: relative standard deviation of each link's mass and inertia in the plant
            against the controller's model (typical 0.05: CAD models of 7-DoF arms differ
            from identified ones by several percent).
        com_error: standard deviation of each link's centre-of-mass offset (m) in the plant
            (typical 0.005 m).
        viscous_friction: extra viscous joint friction the controller does not know
            (N m s/rad, shoulder; scaled by :data:`JOINT_SCALE`; typical 0.5).
        coulomb_friction: Coulomb joint friction (N m, shoulder; scaled by
            :data:`JOINT_SCALE`; typical 0.5 N m for harmonic-drive joints of this size).
        rotor_inertia: extra reflected rotor inertia the controller does not know (kg m^2,
            shoulder; scaled by :data:`JOINT_SCALE`; typical 0.02).
        torque_lag: time constant of the first-order lag between commanded and applied
            torque (s; typical 0.002 s, a current loop of ~80 Hz bandwidth).
        delay_steps: transport delay of the commanded torque in whole servo cycles
            (typical 1, i.e. 2 ms at 500 Hz).
        release_delay: mean delay of the hand's opening after the commanded release (s;
            typical 0.005 s for a fast gripper); each instance draws its own mean within
            +-20 % of it.

    Random (per throw, from the env's generator):

    Attributes:
        release_jitter: standard deviation of the opening delay around the instance's mean
            (s; typical 0.001 s).
        release_velocity_error: relative standard deviation of the ball's release velocity
            per axis, as the ball rolls off the fingers (typical 0.003).
        joint_position_noise: standard deviation of the measured joint angles (rad; typical
            1e-4 rad, a 16-bit encoder).
        joint_velocity_noise: standard deviation of the measured joint velocities (rad/s;
            typical 0.01 rad/s after filtering).
        perception_noise: standard deviation of each coordinate of the observed basket
            position (m; typical 0.005 m for stereo vision at 2-5 m).
    """

    name: str = "custom"
    mass_error: float = 0.0
    com_error: float = 0.0
    viscous_friction: float = 0.0
    coulomb_friction: float = 0.0
    rotor_inertia: float = 0.0
    torque_lag: float = 0.0
    delay_steps: int = 0
    release_delay: float = 0.0
    release_jitter: float = 0.0
    release_velocity_error: float = 0.0
    joint_position_noise: float = 0.0
    joint_velocity_noise: float = 0.0
    perception_noise: float = 0.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "name":
                continue
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise TypeError(f"RobotModel.{f.name} must be a real number, got {value!r}")
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"RobotModel.{f.name} must be finite and >= 0, got {value}")
        if int(self.delay_steps) != self.delay_steps:
            raise ValueError(f"delay_steps must be a whole number, got {self.delay_steps}")

    @property
    def is_ideal(self) -> bool:
        """Whether every imperfection is off (the plant is the controller's model)."""
        return all(getattr(self, n) == 0 for n in (*SYSTEMATIC_EFFECTS, *RANDOM_EFFECTS))

    def without(self, *effects: str) -> RobotModel:
        """This robot with the named effects switched off (set to 0)."""
        unknown = set(effects) - set(SYSTEMATIC_EFFECTS) - set(RANDOM_EFFECTS)
        if unknown:
            raise ValueError(
                f"unknown effects {sorted(unknown)}; known: "
                f"{', '.join((*SYSTEMATIC_EFFECTS, *RANDOM_EFFECTS))}"
            )
        return dataclasses.replace(self, name=f"{self.name}-" + "-".join(effects),
                                   **dict.fromkeys(effects, 0))  # fmt: skip

    def scaled(self, random_scale: float) -> RobotModel:
        """This robot with its random effects multiplied by ``random_scale`` (calibration)."""
        return dataclasses.replace(
            self, **{n: getattr(self, n) * random_scale for n in RANDOM_EFFECTS}
        )

    def instance(self, robot_seed: int = 0) -> RobotInstance:
        """The robot ``robot_seed``: its systematic effects drawn once (repeatable)."""
        if isinstance(robot_seed, bool) or not isinstance(robot_seed, int | np.integer):
            raise TypeError(f"robot_seed must be an integer, got {robot_seed!r}")
        return RobotInstance.draw(self, np.random.default_rng(int(robot_seed)), int(robot_seed))

    def executing_instance(self, robot_seed: int = 0) -> RobotInstance | None:
        """The instance ``robot_seed`` that executes the throws (:meth:`instance`); None for
        the ideal robot, whose law has no instance (commanded = executed)."""
        return None if self.is_ideal else self.instance(robot_seed)

    def to_dict(self) -> dict[str, object]:
        """The fields as plain JSON-able values."""
        return dataclasses.asdict(self)


SYSTEMATIC_EFFECTS = (
    "mass_error", "com_error", "viscous_friction", "coulomb_friction", "rotor_inertia",
    "torque_lag", "delay_steps", "release_delay",
)  # fmt: skip
"""The fields of :class:`RobotModel` that a robot instance fixes."""

PLANT_EFFECTS = ("mass_error", "com_error", "viscous_friction", "coulomb_friction", "rotor_inertia")
"""The systematic effects that make the simulated plant differ from the controller's model."""

RANDOM_EFFECTS = (
    "release_jitter", "release_velocity_error", "joint_position_noise",
    "joint_velocity_noise", "perception_noise",
)  # fmt: skip
"""The fields of :class:`RobotModel` drawn per throw."""


@dataclass(frozen=True)
class RobotInstance:
    """One robot: its systematic effects drawn (arrays per link or joint, SI units).

    Attributes:
        model: the :class:`RobotModel` it was drawn from (its random effects apply per throw).
        mass_scale: (:data:`MAX_BODIES`,) factor on each body's mass and inertia in the
            plant (body 0, the world, is left alone).
        com_offset: (:data:`MAX_BODIES`, 3) added to each link's centre of mass (m).
        damping: (7,) extra viscous friction per joint (N m s/rad).
        frictionloss: (7,) Coulomb friction per joint (N m).
        armature: (7,) extra rotor inertia per joint (kg m^2).
        release_delay: the mean opening delay of this robot's hand (s).
        seed: the ``robot_seed`` it was drawn from (:meth:`RobotModel.instance`), or None.
    """

    model: RobotModel
    mass_scale: np.ndarray = field(repr=False)
    com_offset: np.ndarray = field(repr=False)
    damping: np.ndarray = field(repr=False)
    frictionloss: np.ndarray = field(repr=False)
    armature: np.ndarray = field(repr=False)
    release_delay: float = 0.0
    seed: int | None = None

    @classmethod
    def draw(
        cls, model: RobotModel, rng: np.random.Generator, seed: int | None = None
    ) -> RobotInstance:
        """Draw the systematic effects of ``model`` from ``rng`` (always the same number of
        draws, so that switching one effect off leaves the others' values unchanged);
        ``seed`` names the instance (the seed of ``rng``, if it has one)."""
        masses = rng.standard_normal(MAX_BODIES)
        coms = rng.standard_normal((MAX_BODIES, 3))
        joints = rng.uniform(1.0 - SPREAD, 1.0 + SPREAD, (3, len(JOINT_SCALE)))
        delay = rng.uniform(0.8, 1.2)
        return cls(
            model=model,
            mass_scale=np.clip(1.0 + model.mass_error * masses, 0.5, 1.5),
            com_offset=model.com_error * coms,
            damping=model.viscous_friction * JOINT_SCALE * joints[0],
            frictionloss=model.coulomb_friction * JOINT_SCALE * joints[1],
            armature=model.rotor_inertia * JOINT_SCALE * joints[2],
            release_delay=model.release_delay * delay,
            seed=seed,
        )

    @property
    def perturbs_plant(self) -> bool:
        """Whether the simulated plant differs from the controller's model."""
        return any(getattr(self.model, n) != 0 for n in PLANT_EFFECTS)

    @property
    def has_actuator_dynamics(self) -> bool:
        """Whether the applied torque lags or trails the commanded one."""
        return self.model.torque_lag > 0 or self.model.delay_steps > 0

    def lag(self, step: float) -> float:
        """The first-order lag's weight over a step of ``step`` s: 1 - exp(-step / time
        constant) (1: no lag), the exact response of the lag to a held command."""
        if self.model.torque_lag == 0:
            return 1.0
        return float(-np.expm1(-step / self.model.torque_lag))

    def plant(self, model: mujoco.MjModel) -> mujoco.MjModel:
        """A copy of ``model`` (the controller's model of the arm) as this robot really is:
        its links' masses and inertias scaled, their centres of mass moved, and the arm's
        joints given the friction and rotor inertia the controller does not know."""
        plant = copy.copy(model)
        self.perturb(plant, model)
        return plant

    def perturb(self, plant: mujoco.MjModel, model: mujoco.MjModel) -> None:
        """Write this robot's plant parameters into ``plant``, a model of the same layout
        as ``model`` (the controller's model, left alone), in place: what :meth:`plant`
        does to its copy, so that one model per thread can be every robot in turn
        (domain randomization) with the same bits."""
        if model.nbody > len(self.mass_scale):
            raise ValueError(f"the robot is drawn for {len(self.mass_scale)} bodies at most")
        links = slice(1, model.nbody)  # body 0 is the world
        plant.body_mass[links] = model.body_mass[links] * self.mass_scale[links]
        plant.body_inertia[links] = model.body_inertia[links] * self.mass_scale[links, None]
        plant.body_ipos[links] = model.body_ipos[links] + self.com_offset[links]
        arm = slice(0, len(JOINT_SCALE))
        plant.dof_damping[arm] = model.dof_damping[arm] + self.damping
        plant.dof_frictionloss[arm] = model.dof_frictionloss[arm] + self.frictionloss
        plant.dof_armature[arm] = model.dof_armature[arm] + self.armature

    def throw_noise(
        self, rng: np.random.Generator, release_time: float, duration: float, timestep: float
    ) -> ThrowNoise:
        """The random effects of one throw commanded to release at ``release_time`` s of a
        movement of ``duration`` s on a servo of ``timestep`` s, drawn from ``rng``: the
        opening delay (the instance's mean plus jitter, kept within [0, duration -
        release_time]), the release-velocity error and, over the steps to the real release,
        the feedback noise (drawn only when the robot's joint sensors are noisy; the delay's
        and the velocity error's draws are made whichever effects are off)."""
        m = self.model
        jitter, *velocity = rng.standard_normal(4)
        delay = min(max(0.0, self.release_delay + m.release_jitter * jitter),
                    duration - release_time)  # fmt: skip
        error = m.release_velocity_error * np.array(velocity)
        feedback = NO_NOISE
        if m.joint_position_noise > 0 or m.joint_velocity_noise > 0:
            n_full, partial = release_steps(release_time + delay, timestep)
            steps = n_full + (1 if partial > 0 else 0)
            scale = np.array([m.joint_position_noise, m.joint_velocity_noise])[:, None, None]
            feedback = scale * rng.standard_normal((2, steps, len(JOINT_SCALE)))
        return ThrowNoise(delay, error if m.release_velocity_error > 0 else None, feedback)

    def observe(self, basket: np.ndarray, rng: np.random.Generator | None) -> np.ndarray:
        """The basket position (m) as the robot perceives it: ``basket`` plus noise drawn
        from ``rng`` (None, or no perception noise: exactly ``basket``)."""
        basket = np.asarray(basket, dtype=float)
        if rng is None or self.model.perception_noise == 0:
            return basket.copy()
        return basket + self.model.perception_noise * rng.standard_normal(basket.shape)


@dataclass(frozen=True)
class ThrowNoise:
    """The random effects drawn for one throw.

    Attributes:
        release_delay: opening delay after the commanded release (s).
        velocity_error: (3,) relative error of the release velocity per axis, or None.
        feedback: (2, n_steps, 7) noise of the measured q (rad) and qd (rad/s) per servo
            step, or :data:`throw_env.servo.NO_NOISE` (no rows).
    """

    release_delay: float
    velocity_error: np.ndarray | None
    feedback: np.ndarray


REALISTIC_TYPICAL = RobotModel(
    name="realistic",
    mass_error=0.05,
    com_error=0.005,
    viscous_friction=0.5,
    coulomb_friction=0.5,
    rotor_inertia=0.02,
    torque_lag=0.001,
    delay_steps=0,
    release_delay=0.005,
    release_jitter=0.001,
    release_velocity_error=0.003,
    joint_position_noise=1e-4,
    joint_velocity_noise=0.01,
    perception_noise=0.005,
)
"""The realistic robot with every imperfection at its typical value (the fields' docstrings)."""

RANDOM_SCALE = 4.4453125
"""The factor on :data:`REALISTIC_TYPICAL`'s random effects that makes the paper's robot line
miss by its 3.36 cm on average over instances 0-4 (3.30 cm [3.09, 3.50]):
``python scripts/calibrate_robot.py --out docs/results/robot`` (``calibration.json``)."""

PRESETS: dict[str, RobotModel] = {
    "ideal": RobotModel(name="ideal"),
    "realistic": REALISTIC_TYPICAL.scaled(RANDOM_SCALE),
}
"""The named robots: ``"ideal"`` (the default) and ``"realistic"``."""


def get_robot(robot: str | RobotModel) -> RobotModel:
    """The :class:`RobotModel` named ``robot`` in :data:`PRESETS` (a model is returned as is)."""
    if isinstance(robot, RobotModel):
        return robot
    if not isinstance(robot, str):
        raise TypeError(f"robot must be a preset name or a RobotModel, got {robot!r}")
    if robot not in PRESETS:
        raise ValueError(f"unknown robot {robot!r}; presets: {', '.join(PRESETS)}")
    return PRESETS[robot]
