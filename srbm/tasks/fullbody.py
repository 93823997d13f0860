"""The full-body step of `task=solve` and `task=library`: retarget a solved trajectory to the
full-body robot (``srbm.fullbody``) and judge it (the ``kinematics`` block of a summary).

``cfg.fullbody.enabled=false`` skips it (no qpos, no verdict). The robot's parts are named by
``robot.model``, its model file comes from ``robot.mjcf`` / the robot's environment variable /
``../shared`` / Menagerie (:func:`srbm.robot_model.load_model`).
"""

from __future__ import annotations

from omegaconf import DictConfig

from srbm.errors import ConfigError
from srbm.robot_model import RobotModelNotFound, robot_model_of
from srbm.trajectory import Trajectory


class FullBodyStep:
    """One model and one warm IK problem, reused across the entries of a library."""

    def __init__(self, cfg: DictConfig) -> None:
        from srbm.robot_model import load_model
        from srbm.fullbody import Retargeter, fullbody_config

        try:
            self.settings = fullbody_config(cfg.get("fullbody"))
        except ValueError as exc:
            raise ConfigError(f"fullbody: {exc}") from None
        self.enabled = self.settings.enabled
        self.robot = robot_model_of(cfg.robot) if self.enabled else None
        self.model = load_model(cfg.robot.get("mjcf"), self.robot) if self.enabled else None
        try:
            self.retargeter = Retargeter(self.model, self.settings.retarget, robot=self.robot) if self.enabled else None
        except (KeyError, ValueError, RuntimeError) as exc:  # a model that loads but lacks the named parts
            raise RobotModelNotFound(f"the model is not the {self.robot.name} that robot.model describes: "
                                     f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
        self.last_qpos = None

    def apply(self, tr: Trajectory, initial_qpos=None) -> tuple[Trajectory, dict | None]:
        """``(trajectory carrying qpos/qvel/residuals, verdict)``; unchanged and None when off.
        The first knot's IK starts from ``initial_qpos`` (a joined turn: the running gait's
        configuration there), else from the last trajectory's first knot, else standing."""
        if not self.enabled:
            return tr, None
        from srbm.fullbody import kinematics_verdict

        motion = self.retargeter.run(tr, initial_qpos=initial_qpos if initial_qpos is not None else self.last_qpos)
        self.last_qpos = motion.qpos[0]
        full = motion.attach(tr)
        full.meta = {**(full.meta or {}), "robot": self.robot.name}   # which robot the qpos is of (replay draws it)
        return full, kinematics_verdict(motion, full, self.model, self.settings.tolerances, self.robot)


def fullbody_identity(cfg: DictConfig) -> dict | None:
    """What of the full-body settings changes a library's stored entries (None when off)."""
    from dataclasses import asdict

    from srbm.fullbody import fullbody_config

    settings = fullbody_config(cfg.get("fullbody"))
    return asdict(settings) if settings.enabled else None
