"""The robot description: the one place that knows a robot's parts, and where its model comes from.

``conf/robot/<name>.yaml`` carries, beside the SRBM numbers, a ``model`` block (the schema:
:class:`RobotModel`): the MuJoCo model's sources, the base body, the motors in action order, the
passive and spring joints, the feet and the standing pose. Every module below the config edge
(``srbm.env``, ``srbm.fullbody``, ``srbm.viz``, ``srbm.rl``) reads part names from a
:class:`RobotModel` and names none itself.

Resolution order for the model file: an explicit path (config ``robot.mjcf``), else the
robot's environment variable (``model.env_var``, e.g. ``SRBM_CASSIE_MJCF``), else
``model.shared`` in the ``shared/`` folder beside the checkout (the project's development
layout), else MuJoCo Menagerie's ``model.menagerie`` through the ``mujoco-menagerie`` package
(downloads on first use on a connected machine). A model is never shipped with this repository.

``python -m srbm.robot_model [ROBOT] [PATH]`` prints the SRBM numbers (mass, inertia about the
CoM in the base frame, CoM height) that ``conf/robot/<ROBOT>.yaml`` uses.
"""

from __future__ import annotations

import copy
import functools
import os
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping, Optional

import numpy as np

from srbm.errors import ConfigError, FileProblem

DEFAULT_ROBOT = "cassie"           # conf/config.yaml's robot default: what a bare env or test gets
CONF_ROBOT_DIR = Path(__file__).resolve().parent.parent / "conf" / "robot"
SHARED_DIR = Path(__file__).resolve().parents[2] / "shared"   # the development layout: shared/ beside the checkout


class RobotModelNotFound(FileProblem, RuntimeError):
    """No usable model file for the robot (one line naming where it was looked for)."""


# description fields that only the environment reads, through settings of its own (env.pd,
# env.init.noisy_joints), where a resume compares them: a library's identity and a resume's
# env.robot leave them out, so that descriptions written before they held them compare equal
READ_THROUGH_ENV = ("pd", "init_noise_joints")
PD_KEYS = ("kp", "kd", "action_scale")   # robot.model.pd: the PD loop (srbm.env.schema.PDConfig reads them)


@dataclass
class RobotModel:
    """A robot's full-body description (``robot.model`` in ``conf/robot/<name>.yaml``).

    Lists of two are (left, right). Motors are joint names, each driven by exactly one joint
    actuator, in the order of the policy's actions."""

    name: str = "robot"
    env_var: Optional[str] = None              # environment variable with the model's path
    shared: Optional[str] = None               # the model's path inside ../shared/
    menagerie: Optional[str] = None            # MuJoCo Menagerie's name for it
    base_body: str = "pelvis"                  # the floating base: the SRBM body frame
    motors: list[str] = field(default_factory=list)
    passive_joints: list[str] = field(default_factory=list)    # unactuated joints the policy observes
    # actuated joints the policy does not command (arms, torso): held at the standing pose by a
    # joint PD servo of these gains (N m / rad, N m s / rad), within their actuators' limits
    held_joints: list[str] = field(default_factory=list)
    held_kp: float = 0.0
    held_kd: float = 0.0
    # the joint PD loop the policy's actions drive, {kp, kd, action_scale}: one value per motor,
    # or per leg (the first half of the motors) mirrored; conf/env/locomotion.yaml's env.pd reads it
    pd: dict[str, Any] = field(default_factory=dict)
    # the joints the start states' joint noise perturbs (env.init.noisy_joints reads it): those
    # outside the robot's closed loops, so that the loops stay closed
    init_noise_joints: list[str] = field(default_factory=list)
    spring_joints: list[str] = field(default_factory=list)     # joints the retargeting holds at their springs' rest
    foot_bodies: list[str] = field(default_factory=list)       # (left, right)
    # bodies whose touching the floor is a fall (termination terms' fall_contact)
    fall_bodies: list[str] = field(default_factory=list)
    # named joint sets the reward terms refer to (e.g. hip_roll: the two hip-roll joints)
    joint_groups: dict[str, list[str]] = field(default_factory=dict)
    # (left, right): the SRBM's point feet, also the env's foot point (env.observation.foot_point)
    foot_sites: list[str] = field(default_factory=list)
    # sites added to the model when it is loaded, name -> {body, pos}: feet for a model without
    # foot sites (the file itself is never edited)
    sites: dict[str, Any] = field(default_factory=dict)
    standing_qpos: Optional[list[float]] = None                # a standing pose
    standing_key: Optional[str] = None                         # ... or the model's keyframe of that name
    # (neither: the model's qpos0)

    @classmethod
    def from_plain(cls, data: Mapping[str, Any] | "RobotModel" | None) -> "RobotModel":
        if isinstance(data, RobotModel):
            return data
        if data is None:
            return default_robot_model()
        if hasattr(data, "_metadata"):          # a DictConfig
            from omegaconf import OmegaConf
            data = OmegaConf.to_container(data, resolve=True)
        if not isinstance(data, Mapping):
            raise ConfigError(f"robot.model must be a mapping of settings, got {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(f"robot.model.{unknown[0]}: no such setting ({', '.join(sorted(known))})")
        plain = copy.deepcopy(dict(data))           # nothing shared with the (cached) source
        out = cls(**{k: (list(v) if isinstance(v, tuple) else v) for k, v in plain.items()})
        out.check()
        return out

    def check(self) -> None:
        for name, site in self.sites.items():
            if not isinstance(site, Mapping) or "body" not in site or len(site.get("pos", [])) != 3:
                raise ConfigError(f"robot.model.sites.{name} needs a body and a pos of 3 numbers, got {site}")
        for key in ("foot_bodies", "foot_sites"):
            if len(getattr(self, key)) != 2:
                raise ConfigError(f"robot.model.{key} needs two names (left, right), got {getattr(self, key)}")
        if not self.motors:
            raise ConfigError("robot.model.motors is empty: name the actuated joints in action order")
        unknown = sorted(set(self.pd) - set(PD_KEYS))
        if unknown:
            raise ConfigError(f"robot.model.pd has no setting {unknown}: it takes {', '.join(PD_KEYS)}")

    @property
    def num_motors(self) -> int:
        return len(self.motors)

    def to_plain(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def part(self, path: str) -> Any:
        """The description's entry at a dotted ``path`` (``fall_bodies``, ``joint_groups.hip_roll``),
        copied; a ConfigError naming what there is when there is no such entry."""
        value: Any = self.to_plain()
        walked = []
        for key in path.split("."):
            if not isinstance(value, Mapping) or key not in value:
                have = ", ".join(sorted(value)) if isinstance(value, Mapping) else type(value).__name__
                raise ConfigError(f"robot.{'.'.join([*walked, key])}: the {self.name} description has no such "
                                  f"part (robot.model{'.' if walked else ''}{'.'.join(walked)}: {have})")
            value = value[key]
            walked.append(key)
        return copy.deepcopy(value)


def robot_yaml(name: str) -> Path:
    return CONF_ROBOT_DIR / f"{name}.yaml"


def env_robot_model(robot: Mapping[str, Any] | "RobotModel" | None, env_name: str | None) -> "RobotModel":
    """The description an env runs: ``env.robot``, or, when that is None (an env config written
    by hand), the robot ``env.name`` names (conf/env/locomotion.yaml: the composed robot's name) or else the default
    robot. An ``env.name`` that names another robot than ``env.robot`` is a ConfigError."""
    named = env_name if env_name and robot_yaml(str(env_name)).is_file() else None
    if robot is None:
        return default_robot_model(named or DEFAULT_ROBOT)
    out = RobotModel.from_plain(robot)
    if named is not None and named != out.name:
        raise ConfigError(f"env.name={env_name} is the {named}'s env, but env.robot describes the {out.name}: "
                          f"select both with robot={out.name}, or set env.name")
    return out


def default_robot_model(name: str = DEFAULT_ROBOT) -> RobotModel:
    """The ``model`` block of ``conf/robot/<name>.yaml``, read directly (no Hydra composition): for
    code given no robot config, e.g. a policy saved before robots were declared."""
    return RobotModel.from_plain(_model_block(name))


@functools.lru_cache(maxsize=8)
def _model_block(name: str) -> dict[str, Any]:
    from omegaconf import OmegaConf

    path = robot_yaml(name)
    if not path.is_file():
        known = sorted(p.stem for p in CONF_ROBOT_DIR.glob("*.yaml"))
        raise ConfigError(f"no robot named {name!r} (conf/robot/: {', '.join(known)})")
    block = OmegaConf.load(path).get("model")
    if block is None:
        raise ConfigError(f"{path} has no model block: the robot has no full-body description")
    return OmegaConf.to_container(block, resolve=True)


def robot_model_of(robot_cfg: Mapping[str, Any] | None) -> RobotModel:
    """The description inside a composed ``robot`` config; a ConfigError when it has none (a
    robot YAML with the SRBM numbers only can be solved, not retargeted or simulated)."""
    block = robot_cfg.get("model") if robot_cfg is not None else None
    if block is None:
        raise ConfigError("robot.model is null: this robot has no full-body description (a `model:` block in "
                          "conf/robot/<name>.yaml, README 'Adding a robot'); without one set fullbody.enabled=false")
    return RobotModel.from_plain(block)


def resolve_mjcf(path: str | os.PathLike | None = None, robot: RobotModel | None = None) -> Path | None:
    """The model file to load: ``robot.mjcf``, else ``$<env_var>``, else ``shared/<shared>`` beside
    the checkout; None when only Menagerie can provide it (``robot`` None: the default robot)."""
    robot = RobotModel.from_plain(robot)
    for candidate, origin in ((path, "robot.mjcf"), (os.environ.get(robot.env_var) if robot.env_var else None,
                                                     robot.env_var)):
        if candidate:
            resolved = Path(candidate).expanduser()
            if not resolved.is_file():
                raise RobotModelNotFound(f"{origin} points at {resolved}, which is not a file")
            return resolved.resolve()
    if robot.shared and (SHARED_DIR / robot.shared).is_file():
        return SHARED_DIR / robot.shared
    return None


def load_model(path: str | os.PathLike | None = None, robot: RobotModel | None = None):
    """A compiled ``mujoco.MjModel`` of the robot (see the module docstring for the source;
    ``robot`` None: the default robot)."""
    import mujoco

    robot = RobotModel.from_plain(robot)

    mjcf = resolve_mjcf(path, robot)
    if mjcf is not None:
        if robot.sites:
            return load_spec(mjcf, robot).compile()
        try:
            return mujoco.MjModel.from_xml_path(str(mjcf))
        except ValueError as exc:  # MuJoCo's compiler error: the file is not a usable model
            raise RobotModelNotFound(f"{mjcf} does not load as a MuJoCo model: {str(exc).splitlines()[0]}") from None
    where = f"set robot.mjcf=PATH or {robot.env_var}=PATH" if robot.env_var else "set robot.mjcf=PATH"
    if not robot.menagerie:
        raise RobotModelNotFound(f"No {robot.name} model: {where}")
    try:
        import mujoco_menagerie as mm  # optional dependency: pip install srbm[menagerie]
    except ImportError as exc:
        raise RobotModelNotFound(
            f"No {robot.name} model: {where}, or `pip install mujoco-menagerie` to fetch MuJoCo "
            f"Menagerie's {robot.menagerie}") from exc
    entry = mm.get(robot.menagerie)
    return entry.model(entry.default_scene)


def load_spec(mjcf: str | os.PathLike, robot: RobotModel | None = None):
    """The model file as an ``MjSpec`` with the description's added sites (for edits before
    compiling: a floor, a height field)."""
    import mujoco

    robot = RobotModel.from_plain(robot)
    try:
        spec = mujoco.MjSpec.from_file(str(mjcf))
    except ValueError as exc:
        raise RobotModelNotFound(f"{mjcf} does not load as a MuJoCo model: {str(exc).splitlines()[0]}") from None
    for name, site in robot.sites.items():
        body = spec.body(str(site["body"]))
        if body is None:
            raise RobotModelNotFound(f"robot.model.sites.{name}: {mjcf} has no body {site['body']!r}")
        body.add_site(name=str(name), pos=[float(v) for v in site["pos"]])
    return spec


def joint_actuators(model, joints: list[int], names: list[str]) -> np.ndarray:
    """The one joint actuator on each of ``joints`` (ids; ``names`` for the error)."""
    import mujoco

    out = []
    for j, name in zip(joints, names):
        match = [a for a in range(model.nu) if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
                 and model.actuator_trnid[a, 0] == j]
        if len(match) != 1:
            raise ValueError(f"expected exactly one actuator on joint {name!r}, found {len(match)}")
        out.append(match[0])
    return np.array(out, dtype=int)


def standing_qpos(model, robot: RobotModel | None = None) -> np.ndarray:
    """The robot's standing pose where it fits the model's layout, else the model's qpos0
    (``robot`` None: the default robot's description)."""
    robot = RobotModel.from_plain(robot)
    if robot.standing_qpos is not None and model.nq == len(robot.standing_qpos):
        return np.array(robot.standing_qpos, dtype=float)
    if robot.standing_key is not None:
        import mujoco

        key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, robot.standing_key)
        if key < 0:
            raise RobotModelNotFound(f"robot.model.standing_key: the {robot.name} model has no keyframe "
                                     f"{robot.standing_key!r}")
        return model.key_qpos[key].copy()
    return model.qpos0.copy()


def composite_rigid_body(model, qpos: np.ndarray | None = None,
                         robot: RobotModel | None = None) -> dict[str, np.ndarray | float]:
    """Mass, CoM and rotational inertia about the CoM of the whole robot in one pose (``qpos``
    None: standing; ``robot`` None: the default robot's description).

    The inertia is expressed in the base body's frame (the SRBM body frame), summing each body's
    inertia rotated into that frame plus the parallel-axis term of its offset from the CoM, over
    the base body's subtree (the robot: not other bodies of the world, e.g. a parked dummy).
    """
    import mujoco

    robot = RobotModel.from_plain(robot)
    data = mujoco.MjData(model)
    data.qpos[:] = standing_qpos(model, robot) if qpos is None else qpos
    mujoco.mj_forward(model, data)
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, robot.base_body)
    in_robot = _subtree(model, base) if base >= 0 else np.arange(model.nbody) > 0
    masses = np.where(in_robot, model.body_mass, 0.0)
    total = float(masses.sum())
    com = (masses[:, None] * data.xipos).sum(axis=0) / total
    r_base = data.xmat[base].reshape(3, 3) if base >= 0 else np.eye(3)
    inertia_world = np.zeros((3, 3))
    for b in np.flatnonzero(in_robot):
        r_body = data.ximat[b].reshape(3, 3)
        local = np.diag(model.body_inertia[b])
        d = data.xipos[b] - com
        inertia_world += r_body @ local @ r_body.T + masses[b] * (d @ d * np.eye(3) - np.outer(d, d))
    inertia_body = r_base.T @ inertia_world @ r_base
    return {"mass": total, "com": com, "inertia": 0.5 * (inertia_body + inertia_body.T),
            "com_height": float(com[2])}


def _subtree(model, root: int) -> np.ndarray:
    """(nbody,) bool: the bodies of ``root``'s subtree (bodies come after their parents)."""
    inside = np.zeros(model.nbody, bool)
    inside[root] = True
    for b in range(root + 1, model.nbody):
        inside[b] = inside[model.body_parentid[b]]
    return inside


def default_robot_value(path: str) -> Any:
    """``${default_robot:fall_bodies}``: a part of the default robot's description. The term
    YAMLs now name robot parts as ``robot.<path>`` strings (srbm/env/manager.py); this resolver
    stays for configs saved before that (``${oc.select:robot.model.<path>,${default_robot:<path>}}``)."""
    return default_robot_model().part(str(path))


def robot_tag(name) -> str:
    """``""`` for the default robot (or none), ``"-<name>"`` for another: what a library
    directory's name carries, so that two robots' libraries never share one."""
    return "" if name in (None, DEFAULT_ROBOT) else f"-{name}"


def register_robot_resolvers() -> None:
    """The config resolvers above, registered once per process (on this module's import, so
    that a config unpickled in a worker process resolves too)."""
    from omegaconf import OmegaConf

    for name, func in (("default_robot", default_robot_value), ("robot_tag", robot_tag)):
        if not OmegaConf.has_resolver(name):
            OmegaConf.register_new_resolver(name, func)


register_robot_resolvers()


def main() -> None:
    """`python -m srbm.robot_model [ROBOT] [PATH]`: print the numbers conf/robot/<ROBOT>.yaml uses."""
    import sys

    robot = default_robot_model(sys.argv[1] if len(sys.argv) > 1 else DEFAULT_ROBOT)
    model = load_model(sys.argv[2] if len(sys.argv) > 2 else None, robot)
    body = composite_rigid_body(model, robot=robot)
    np.set_printoptions(precision=4, suppress=True)
    print(f"mass: {body['mass']:.3f}  # kg")
    print(f"inertia (kg m^2, about the CoM, {robot.base_body} frame):")
    print(body["inertia"])
    print(f"com_height: {body['com'][2]:.4f}  # m, standing pose")


if __name__ == "__main__":
    main()
