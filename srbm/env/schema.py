"""Dataclass schemas of the environment's config groups (``env``, ``reward``, ``termination``,
``randomization``).

``register_env_schemas(cs)`` stores them under ``schema/env``, ``schema/reward`` and
``schema/randomization``; each YAML of ``conf/env``, ``conf/reward`` and ``conf/randomization``
extends its schema with ``defaults: [/schema/<group>/<name>@_here_, _self_]``, so a misspelt key
fails while Hydra composes the config. The parameters of a term (``params``) are free-form here
and are checked against the term function's signature when the environment is built.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING


# ---------------------------------------------------------------------- env
@dataclass
class RatesConfig:
    policy_hz: float = 40.0      # policy rate (paper §V: 40 Hz); 1 / (sim.timestep * policy_hz) substeps
                                 # per policy step


@dataclass
class SimConfig:
    """MuJoCo settings (``conf/env/sim/*.yaml``): the PD substeps per policy step follow the timestep.
    The defaults are the paper's setting, cassie.xml's own ``<option>`` (``env/sim=paper``)."""

    solver: str = "PGS"          # PGS | CG | Newton (srbm.env.sim.SOLVERS)
    iterations: int = 50         # constraint solver iterations
    ls_iterations: int = 50      # line-search iterations (CG, Newton)
    timestep: float = 0.0005     # s; 1 / (timestep * rates.policy_hz) must be a whole number
    tolerance: float = 1.0e-8    # the solver stops early below this improvement
    integrator: str = "Euler"    # Euler | implicitfast | implicit | RK4 (srbm.env.sim.INTEGRATORS)
    max_joint_velocity: float = 1000.0   # |qvel| (rad/s or m/s) on any dof above this: the simulation diverged


@dataclass
class PDConfig:
    # joint-space PD gains (N m / rad, N m s / rad) in the robot's motor order (robot.model.motors), and the scale that
    # maps an action in [-1, 1] to a set-point offset (rad) around the nominal standing pose. conf/env/locomotion.yaml
    # takes them from the composed robot (robot.model.pd); None: the env's robot description's pd
    kp: Optional[list[float]] = None
    kd: Optional[list[float]] = None
    action_scale: Optional[list[float]] = None
    centre: str = "standing"     # what an action offsets: standing | reference (srbm.env.actions)


@dataclass
class InitConfig:
    mode: str = "reference"          # reference | standing | mixture (srbm.env.start_states)
    reference_fraction: float = 0.5  # mixture: the share of episodes that start on the reference
    random_phase: bool = True        # start the looped reference at a uniform random phase (as osudrl/apex)
    velocity_fraction: float = 1.0   # start with this fraction of the reference CoM velocity
    velocity_noise: float = 0.1      # m/s, uniform +- on each pelvis linear velocity component
    angular_velocity_noise: float = 0.1  # rad/s, uniform +- on each body-frame component
    tilt_noise: float = 0.05         # rad, uniform +- roll and pitch added to the reference's q
    yaw_noise: float = 0.05          # rad, uniform +- yaw
    joint_noise: float = 0.05        # rad, uniform +- on each joint in noisy_joints
    # the joints outside the robot's closed loops; None: the robot's (env.robot.init_noise_joints)
    noisy_joints: Optional[list[str]] = None
    ground_clearance: float = 0.0    # m between the lowest foot point and the floor


@dataclass
class ObservationConfig:
    # foot point in the foot body's frame: the "estimated foot position" of the observation and the
    # foot of the foot-position rewards. None: the robot's foot sites' (env.robot.foot_sites, the
    # same offset in both feet; Cassie's `left-foot-pt`, (0.01965, 0.05375, 0))
    foot_point: Optional[list[float]] = None
    # the observation's blocks, in order: name -> {func, params, noise, clip} (srbm/env/observations.py;
    # conf/env/observation/paper.yaml, the published policies' layout). Empty: that layout
    # (configs saved before the observation was declared)
    terms: dict[str, Any] = field(default_factory=dict)
    # sensor noise: a block of the observation (a name of `terms`) -> the standard deviation of
    # zero-mean Gaussian noise added to it at every step (its units)
    noise: dict[str, float] = field(default_factory=dict)


@dataclass
class CommandConfig:
    speed: Optional[float] = None                 # fixed commanded speed, m/s; null -> uniform in speed_range
    speed_range: Optional[list[float]] = None     # [lo, hi]; null -> the reference provider's range
                                                  # (the library's, provider.speed_range)
    # a curriculum's emphasis: with probability focus_fraction the speed is drawn uniformly from
    # focus_range ([lo, hi], inside the speed range) instead; null -> no emphasis
    focus_range: Optional[list[float]] = None
    focus_fraction: float = 0.5
    # mid-episode changes (srbm/env/commands.py; asked for by the speed_step / speed_changes
    # events): the commanded speed moves towards a new goal at `rate`, and the reference follows
    # through the running references at the commanded speed rounded to `quantum`
    rate: float = 2.0                             # m/s² (3.0 -> 0.5 m/s in 1.25 s)
    quantum: float = 0.1                          # m/s (run_speeds' spacing: its entries)
    # the TO's speed changes instead of the ramp (srbm/env/speed_changes.py): library directories
    # of library=speed_changes, one per end speed (relative: to the working directory, else to the
    # repository); []: off. Used for a goal more than transition_min m/s from the reference's speed
    transitions: list[str] = field(default_factory=list)
    transition_min: float = 0.25                  # m/s


@dataclass
class TurnsConfig:
    """Turn commands (srbm/env/turns.py): the joined-turn libraries, a name -> library directory
    (relative: to the working directory, else to the repository), each turning by its own angle
    (+ left); loaded only when a turn is asked for (the env's turn events check theirs at start)."""

    libraries: dict[str, str] = field(default_factory=lambda: {
        "left": "outputs/libraries/joined_turn_speeds", "right": "outputs/libraries/joined_turn_right_speeds"})
    # what a turn does to the reference (srbm/env/turns.py, TURN_REFERENCES): joined (the joined-turn
    # library's turn spliced in) or heading (issue 24's ablation: no turn reference; the running
    # reference and its heading frame turn by the angle at once at the turn's start)
    reference: str = "joined"
    periods: float = 3.0                          # heading: running periods a turn lasts (the joined turns' 6 steps)
    speed_range: Optional[list[float]] = None     # heading: speeds a turn is accepted at (null: every speed)


@dataclass
class TerrainConfig:
    """The floor as a height field (srbm/env/terrain.py), shaped by the `terrain` event."""

    enabled: bool = False
    length: float = 100.0        # m along x, from `back` m behind the robot's start
    width: float = 10.0          # m along y, centred on y = 0
    resolution: float = 0.1      # m per cell
    back: float = 5.0
    max_height: float = 0.25     # m above z = 0 the field can reach
    max_depth: float = 0.15      # m below


@dataclass
class JiminyJointConfig:
    """One row of the Jiminy backend's joint map: our (MuJoCo) joint's angle is
    ``sign * q_jiminy + offset`` (its velocity ``sign * v_jiminy``)."""

    joint: str = MISSING         # the Jiminy (URDF) joint
    sign: float = 1.0            # +1 or -1
    offset: float = 0.0          # rad


@dataclass
class JiminySpringConfig:
    """A passive Jiminy joint kept as a torsional spring-damper (torque -k (q - rest) - d v)."""

    stiffness: float = MISSING   # N m / rad
    damping: float = 0.0         # N m s / rad
    rest: float = 0.0            # rad


@dataclass
class JiminyRodConfig:
    """A closed loop as a Jiminy distance constraint between a point on each of two frames
    (Cassie's achilles rod: gym_jiminy's "pushrod")."""

    frame_a: str = MISSING                       # a Jiminy frame ...
    point_a: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])   # ... and the point in it (m)
    frame_b: str = MISSING
    point_b: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    length: Optional[float] = None               # m; null: the distance in the episode's start state
    baumgarte_freq: float = 20.0                 # Hz, the constraint's stabilisation


@dataclass
class JiminyConfig:
    """The Jiminy backend's robot and its map onto ours (``env.backend=jiminy``;
    ``conf/env/sim/jiminy.yaml`` fills it; srbm/env/jiminy_sim.py). The files are resources of an
    installed Python package (``package``), relative to it."""

    package: Optional[str] = None      # e.g. gym_jiminy.envs (gym_jiminy_zoo's robots)
    urdf: Optional[str] = None         # the robot (its meshes are found beside it)
    hardware: Optional[str] = None     # jiminy's hardware file: motors, sensors, the colliding bodies
    options: Optional[str] = None      # jiminy's options file: the engine's stepper and contact model
    contact_corners: Optional[list[int]] = None   # bounding-box corners kept as contact points; null: all 8
    base_frame: Optional[str] = None   # the Jiminy frame of our base body (the free-flyer's)
    # our joint (robot.model's names) -> its Jiminy joint, sign and offset; every motor and
    # every observed passive joint must be here
    joints: dict[str, JiminyJointConfig] = field(default_factory=dict)
    foot_frames: list[str] = field(default_factory=list)   # Jiminy frames of robot.foot_bodies, in order
    locked: list[str] = field(default_factory=list)        # Jiminy joints locked at 0 (a mapped one reads its offset)
    springs: dict[str, JiminySpringConfig] = field(default_factory=dict)   # Jiminy joints as spring-dampers
    rods: dict[str, JiminyRodConfig] = field(default_factory=dict)        # distance constraints
    friction: Optional[float] = None    # ground friction coefficient; null: the options file's
    motor_velocity_limit: bool = True   # Jiminy's motor torque-speed derating (false: constant torque limit)
    # Jiminy's contact options over the options file's (engine "contacts": model constraint |
    # spring_damper, stiffness N/m and damping N s/m per contact point, transitionEps, ...)
    contacts: dict[str, Any] = field(default_factory=dict)
    # properties taken from the MuJoCo model instead of Jiminy's own files, to close one
    # difference at a time (srbm.env.jiminy_sim.MUJOCO_MATCHES): rotor_inertia, masses, joint_damping
    match: list[str] = field(default_factory=list)


@dataclass
class EnvConfig:
    name: Optional[str] = None   # conf/env/<name>.yaml's own name
    # the robot's full-body description (srbm/robot_model.py RobotModel): conf/env/*.yaml takes it
    # from the composed robot (robot.model); None: the default robot's (conf/robot/)
    robot: Optional[Any] = None
    backend: str = "mujoco"      # srbm.env.ENV_BACKENDS: mujoco (CPU, batched in one process) | jiminy
                                 # (env/sim=jiminy: srbm/env/jiminy_sim.py, needs the jiminy extra)
    rates: RatesConfig = field(default_factory=RatesConfig)
    pd: PDConfig = field(default_factory=PDConfig)
    episode_steps: int = 250     # policy steps per episode: 6.25 s at 40 Hz (paper §V)
    sim: SimConfig = field(default_factory=SimConfig)
    init: InitConfig = field(default_factory=InitConfig)
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    command: CommandConfig = field(default_factory=CommandConfig)
    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    turns: TurnsConfig = field(default_factory=TurnsConfig)
    jiminy: JiminyConfig = field(default_factory=JiminyConfig)   # the jiminy backend's (unused by mujoco)
    # actuation delay (s, a whole number of physics steps below one policy step): a step's new
    # set-points take effect this long after the step starts; the previous ones hold until then
    action_latency: float = 0.0
    # reference clock: width (s) of the box filter that turns the reference's 0/1 contact
    # schedule into the piecewise-linear clock of the clock reward (the ramp width)
    clock_smoothing: float = 0.05


# ---------------------------------------------------------------------- reward
@dataclass
class RewardTermConfig:
    func: str = MISSING             # name in srbm.env.rewards.REWARD_TERMS
    weight: float = 0.0             # 0 -> the term is skipped
    params: dict[str, Any] = field(default_factory=dict)


@dataclass
class RewardConfig:
    name: str = MISSING
    # divide the weighted sum by the sum of the *active* |weights| (2.45 for the paper's reward),
    # so the reward stays in [0, 1]; a term set to 0 (train.ablate_terms) then scales every other
    # term up. false: the raw weighted sum, each term's scale independent of the others
    normalize: bool = True
    terms: dict[str, RewardTermConfig] = field(default_factory=dict)


# ---------------------------------------------------------------------- termination
@dataclass
class TerminationTermConfig:
    func: str = MISSING             # name in srbm.env.terminations.TERMINATION_TERMS
    weight: Optional[float] = None  # 0 -> the term is switched off; otherwise unused
    params: dict[str, Any] = field(default_factory=dict)


@dataclass
class TerminationConfig:
    name: str = MISSING
    terms: dict[str, TerminationTermConfig] = field(default_factory=dict)


# ---------------------------------------------------------------------- randomization
@dataclass
class EventTermConfig:
    func: str = MISSING             # name in srbm.env.randomization.EVENT_TERMS
    mode: str = "reset"             # startup (once per robot) | reset (every episode; the paper's table II)
                                    # | interval (before every policy step: disturbances such as push)
    params: dict[str, Any] = field(default_factory=dict)


@dataclass
class RandomizationConfig:
    name: str = MISSING
    terms: dict[str, EventTermConfig] = field(default_factory=dict)


def register_env_schemas(cs: ConfigStore) -> None:
    """Store the schemas: ``schema/env/locomotion``, ``schema/reward/reward``,
    ``schema/randomization/randomization``."""
    cs.store(group="schema/env", name="locomotion", node=EnvConfig)
    cs.store(group="schema/env", name="observation", node=ObservationConfig)
    cs.store(group="schema/reward", name="reward", node=RewardConfig)
    cs.store(group="schema/termination", name="termination", node=TerminationConfig)
    cs.store(group="schema/randomization", name="randomization", node=RandomizationConfig)
