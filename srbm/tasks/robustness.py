"""``task=robustness``: a policy's survival under the scenarios of ``robustness`` at each speed.

    python -m srbm task=robustness checkpoint=policies/run_reference.pt env/sim=paper
    python -m srbm task=robustness checkpoint=... '~robustness.scenarios.friction' 'robustness.speeds=[1.0]'

The work is :mod:`srbm.rl.robustness`; this command checks the scenarios, loads the policy (its
networks, reward and ``env.pd`` from the file, the environment from the command) and writes
``summary.json`` (every row), ``robustness.md`` (the table), ``robustness.png`` (survival
against each scenario's first grid param), ``turn_paths.png`` (where turns were asked for: the
top view of the CoM paths against the reference) and ``recordings/<variant>.rrd`` (one episode of each
variant in Rerun, the push drawn as an arrow; ``robustness.record=false``: none) into the run
directory.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from srbm.errors import ConfigError
from srbm.io import atomic_write_json, atomic_write_text
from srbm.tasks import TASKS
from srbm.tasks.rl_config import require_groups, rl_provider, rl_run


@TASKS.register("robustness")
def robustness_task(cfg: DictConfig, out_dir: Path) -> dict:
    require_groups(cfg, "robustness", "train", "env", "randomization", "robustness")
    if not cfg.get("checkpoint"):
        raise ConfigError("task=robustness needs checkpoint=PATH (a policy file, checkpoint.pt or run directory)")
    from srbm.rl import robustness
    from srbm.rl.checkpoint import load_checkpoint, resolve_checkpoint

    run = rl_run(cfg)
    rcfg = dict(run.config["robustness"])
    speeds = [float(s) for s in rcfg.get("speeds") or []]
    if not speeds:
        raise ConfigError("robustness.speeds is empty")
    found = robustness.variants(rcfg.get("scenarios"))
    if not found:
        raise ConfigError("robustness.scenarios is empty")
    robustness.check_variants(run.randomization, found, run.env)
    provider = rl_provider(cfg, run)
    lo, hi = provider.speed_range
    for where, asked in [("robustness.speeds", speeds)] + [(f"robustness.scenarios.{v['scenario']}.speeds", v["speeds"])
                                                           for v in found if v["speeds"]]:
        bad = [s for s in asked if not lo - 1e-9 <= s <= hi + 1e-9]
        if bad:
            raise ConfigError(f"{where}: {bad[0]} is outside the reference library's range [{lo}, {hi}] m/s")

    from srbm.rl.collector import env_factory
    from srbm.rl.eval_episodes import episode_env_configs
    from srbm.rl.evaluate import policy_env_config, policy_models

    path = resolve_checkpoint(str(cfg.checkpoint))
    state = load_checkpoint(path)
    models = policy_models(state)
    env_base = policy_env_config(run.env, state)

    def make_factory(variant, speed: float):
        env = episode_env_configs(env_base, speed)
        env = OmegaConf.to_container(OmegaConf.merge(env, variant["env"]), resolve=True) if variant["env"] else env
        return env_factory(env, state["reward"],
                           robustness.scenario_randomization(run.randomization, variant), provider, run.mjcf,
                           state["model_config"], termination_cfg=run.termination)

    seeds = [int(s) for s in rcfg.get("seeds") or [run.seed]]
    rows = robustness.run(models, make_factory, found, speeds, int(rcfg.get("episodes", 10)),
                          int(rcfg.get("steps", 250)), seeds, progress=bool(run.train.progress))
    text = robustness.table(rows)
    out = Path(out_dir)
    recordings = {}
    if bool(rcfg.get("record", True)):
        recordings = robustness.record(models, make_factory, found, max(speeds), int(rcfg.get("steps", 250)),
                                       seeds[0], out / "recordings")
    atomic_write_text(out / "robustness.md", text + "\n")
    figure = robustness.plot(rows, out / "robustness.png")
    turn_paths = robustness.plot_turn_paths(rows, out / "turn_paths.png")
    summary = {"task": "robustness", "checkpoint": str(path), "env_steps": int(state["env_steps"]),
               "sim": run.env.get("sim"), "randomization": (run.randomization or {}).get("name"), "seeds": seeds,
               "episodes": int(rcfg.get("episodes", 10)), "steps": int(rcfg.get("steps", 250)),
               "plot": None if figure is None else str(figure),
               "turn_paths": None if turn_paths is None else str(turn_paths), "recordings": recordings, "rows": rows}
    atomic_write_json(out / "summary.json", summary)
    print(text)
    return summary
