"""``task=robustness``: scenarios (declared event terms) x speeds on a published policy, end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import REPO, cassie_xml, run_cli
from srbm.errors import ConfigError

POLICY = REPO / "policies" / "run_reference.pt"


def only(*names: str) -> list[str]:
    """Overrides that drop every scenario of conf/robustness/default.yaml but ``names``."""
    from omegaconf import OmegaConf

    declared = OmegaConf.load(REPO / "conf" / "robustness" / "default.yaml").scenarios
    return [f"~robustness.scenarios.{n}" for n in declared if n not in names]


def test_pushes_that_topple_and_pushes_that_do_not(reference_library, tmp_path):
    """run_reference.pt at 1 m/s: no push (force 0) changes nothing against the plain scenario;
    1500 N for 0.2 s (300 N s, ~9 m/s on 33 kg) topples it from behind and from the side. The
    table, the plot and summary.json are written."""
    out = tmp_path / "rob"
    proc = run_cli("task=robustness", f"checkpoint={POLICY}", "robustness.speeds=[1.0]", "robustness.episodes=2",
                   "robustness.steps=100", "robustness.scenarios.push.grid={push: {force: [0, 1500], direction_deg: [0, 90]}}",
                   "robustness.scenarios.push.terms.push.params.time=1.0",
                   "robustness.scenarios.push.terms.push.params.duration=0.2", *only("plain", "push"),
                   "train.progress=false", f"robot.mjcf={cassie_xml()}", f"reference.dir={reference_library}",
                   f"hydra.run.dir={out}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    survival = {r["variant"]: r["survived_fraction"] for r in summary["rows"]}
    assert set(survival) == {"plain", "push force=0 direction_deg=0", "push force=0 direction_deg=90",
                             "push force=1500 direction_deg=0", "push force=1500 direction_deg=90"}
    assert survival["plain"] == 1.0
    assert survival["push force=0 direction_deg=0"] == survival["push force=0 direction_deg=90"] == 1.0
    assert survival["push force=1500 direction_deg=0"] == survival["push force=1500 direction_deg=90"] == 0.0
    lengths = {r["variant"]: r["mean_episode_length"] for r in summary["rows"]}
    assert lengths["push force=1500 direction_deg=0"] > 40           # it ran until the push (1 s = 40 steps)
    assert "| push force=1500 direction_deg=90 | 0% " in (out / "robustness.md").read_text()
    assert (out / "robustness.png").stat().st_size > 10_000
    # the recording of each variant; the push drawn as an arrow of 1500 N / PUSH_ARROW_N m, into
    # the pelvis from its right (+y), while the push lasts (1.0-1.2 s)
    from test_viz_cassie import read_rrd, timed

    from srbm.viz.robustness_recordings import PUSH_ARROW_N

    assert set(summary["recordings"]) == set(survival)
    chunks = read_rrd(summary["recordings"]["push force=1500 direction_deg=90"])
    times, vectors = timed(chunks["/robustness/robot/world/push"], "Arrows3D:vectors")
    shown = [(t, np.array(v[0])) for t, v in zip(times, vectors) if v]
    assert shown and all(1.0 - 1e-9 <= t <= 1.2 + 0.026 for t, _ in shown)
    np.testing.assert_allclose(shown[1][1], [0.0, 1500 / PUSH_ARROW_N, 0.0], atol=1e-6)
    assert "/robustness/robot/world/push" not in read_rrd(summary["recordings"]["plain"])


def test_a_speed_step_a_long_episode_and_two_seeds(reference_library, tmp_path):
    """A step of the goal 2.0 -> 0.5 m/s at 1 s: every full episode gets a recovery time, within
    the 5 s after the step; a scenario of its own episode length (300 steps, over the 100 of the
    others) runs that long; two seeds give two rows per cell, pooled in the table with their range."""
    out = tmp_path / "rob"
    proc = run_cli("task=robustness", f"checkpoint={POLICY}", "robustness.speeds=[2.0]", "robustness.episodes=2",
                   "robustness.steps=240", "robustness.seeds=[0,1]", "robustness.record=false",
                   *only("plain", "speed_step", "long"),
                   "robustness.scenarios.speed_step.grid.speed_step.to=[0.5]",
                   "robustness.scenarios.speed_step.terms.speed_step.params.time=1.0",
                   "robustness.scenarios.long.env.episode_steps=300", "robustness.scenarios.long.steps=300",
                   "train.progress=false", f"robot.mjcf={cassie_xml()}", f"reference.dir={reference_library}",
                   f"hydra.run.dir={out}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = json.loads((out / "summary.json").read_text())["rows"]
    assert [(r["variant"], r["seed"]) for r in rows] == [("plain", 0), ("plain", 1), ("speed_step to=0.5", 0),
                                                         ("speed_step to=0.5", 1), ("long", 0), ("long", 1)]
    step = [r for r in rows if r["scenario"] == "speed_step"]
    plain = [r for r in rows if r["scenario"] == "plain"]
    assert all(r["recovery_times"] is None for r in plain)
    for r in step:
        survivors = round(r["survived_fraction"] * r["episodes"])
        assert len(r["recovery_times"]) == survivors
        assert all(x is None or 0.0 <= x <= 5.0 for x in r["recovery_times"])
    assert all(r["steps"] == 300 for r in rows if r["scenario"] == "long")
    assert all(r["steps"] == 240 for r in rows if r["scenario"] != "long")
    long_lengths = [r["mean_episode_length"] for r in rows if r["scenario"] == "long"]
    assert max(long_lengths) > 240
    text = (out / "robustness.md").read_text()
    assert "Recovery of the commanded speed" in text and "| speed_step to=0.5 |" in text
    assert all(r["max_lateral_offset_end"] is None or 0 <= r["max_lateral_offset_end"] < 1.0 for r in rows)


def test_recovery_time_is_when_the_averaged_speed_stays_within_the_tolerance():
    from srbm.rl.eval_episodes import recovery_times

    t = np.arange(1, 241) * 0.025                       # 6 s
    goal = np.where(t < 2.0, 2.0, 0.5)
    vx = np.where(t < 2.0, 2.0, np.maximum(0.5, 2.0 - 1.0 * (t - 2.0)))   # falls at 1 m/s² from 2 s
    # the 0.5 s average is within 0.2 of 0.5 once the centred window's mean is <= 0.7: t = 3.3 + 0.25 / 2 ...
    got = recovery_times(t, vx, goal, 240, after=2.0)
    win = np.array([vx[(t >= x - 0.25) & (t <= x + 0.25)].mean() for x in t])
    first_ok = t[np.flatnonzero((t >= 2.0) & (np.abs(win - goal) > 0.2))[-1] + 1]
    assert got == pytest.approx(first_ok - 2.0) and 1.0 < got < 1.5
    assert recovery_times(t, np.full(240, 2.0), np.full(240, 2.0), 240, after=2.0) == 0.0   # never left
    assert recovery_times(t, np.full(240, 2.0), goal, 240, after=2.0) is None               # never came back
    assert recovery_times(t, vx, goal, 60, after=2.0) is None                               # ended before it


def test_a_scenario_with_its_own_speeds_runs_only_at_them(monkeypatch):
    """``speeds`` in a scenario replaces robustness.speeds for it alone (a step down only from the top)."""
    import srbm.rl.eval_episodes as eval_episodes
    from srbm.rl import robustness

    asked = []

    def fake(models, factory, speed, episodes, steps, seed=0, recover_after=None):
        asked.append((factory, speed, seed))
        return {"survived_fraction": 1.0}

    monkeypatch.setattr(eval_episodes, "evaluate_episodes", fake)
    found = robustness.variants({"plain": {}, "down": {"speeds": [3.0], "terms": {
        "speed_step": {"func": "speed_step", "mode": "interval", "params": {"time": 2.0, "to": 0.5}}}}})
    assert [v["speeds"] for v in found] == [None, [3.0]] and found[1]["recover_after"] == 2.0
    rows = robustness.run(None, lambda v, s: v["label"], found, [0.5, 1.0], 2, 100, [0, 1], progress=False)
    assert [(r["variant"], r["speed"], r["seed"]) for r in rows] == [
        ("plain", 0.5, 0), ("plain", 0.5, 1), ("plain", 1.0, 0), ("plain", 1.0, 1), ("down", 3.0, 0), ("down", 3.0, 1)]
    assert [a[:2] for a in asked][-1] == ("down", 3.0)
    with pytest.raises(ConfigError, match=r"robustness.scenarios.down.speeds is empty"):
        robustness.variants({"down": {"speeds": []}})


@pytest.mark.parametrize("override, message", [
    ("+robustness.scenarios.push.grid.push.forse=[1]", "forse"),
    ("+robustness.scenarios.push.grid.pusj={force: [1]}", "no term 'pusj'"),
    ("robustness.scenarios.push.terms.push.func=psh", "psh"),
    ("robustness.speeds=[]", "robustness.speeds is empty"),
    ("+robustness.scenarios.long.speeds=[9.0]", "robustness.scenarios.long.speeds: 9.0 is outside"),
    ("+robustness.scenarios.long.speeds=[fast]", "speeds in m/s"),
    ("robustness.scenarios.bumps.env.terrain.enabled=false", "add env.terrain.enabled=true"),
    ("+robustness.scenarios.long.env.episode_step=5", "episode_step"),
    ("robustness.scenarios.latency.grid.env.action_latency=[0.0013]", "env.action_latency=0.0013"),
])
def test_a_bad_scenario_is_one_line(reference_library, tmp_path, override, message):
    speeds = [] if override.startswith("robustness.speeds") else ["robustness.speeds=[1.0]"]   # in the session's library
    proc = run_cli("task=robustness", f"checkpoint={POLICY}", override, *speeds, f"reference.dir={reference_library}",
                   f"hydra.run.dir={tmp_path / 'r'}")
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and message in lines[0], lines


def test_the_robust_policy_survives_the_slow_down_that_topples_the_reference_policy(reference_library, tmp_path):
    """The commanded speed stepped 2.0 -> 0.5 m/s 1 s into the episode, on the paper's simulation
    setting with paper randomization: the published fine-tune policies/run_robust.pt survives every
    episode and settles to the new speed; run_reference.pt, trained on steady commands only, falls
    in most (its committed table: 20 % at 2 m/s, docs/robustness.md)."""
    survival = {}
    for name in ("run_robust", "run_reference"):
        out = tmp_path / name
        proc = run_cli("task=robustness", f"checkpoint={REPO / 'policies' / f'{name}.pt'}", "env/sim=paper",
                       "robustness.speeds=[2.0]", "robustness.episodes=4", "robustness.steps=200",
                       "robustness.record=false", *only("speed_step"),
                       "robustness.scenarios.speed_step.grid.speed_step.to=[0.5]",
                       "robustness.scenarios.speed_step.terms.speed_step.params.time=1.0",
                       "train.progress=false", f"robot.mjcf={cassie_xml()}", f"reference.dir={reference_library}",
                       f"hydra.run.dir={out}")
        assert proc.returncode == 0, proc.stderr[-3000:]
        (row,) = json.loads((out / "summary.json").read_text())["rows"]
        survival[name] = row["survived_fraction"]
        if name == "run_robust":
            assert row["recovered_fraction"] == 1.0 and row["max_recovery_time"] < 4.0, row
    assert survival["run_robust"] == 1.0 and survival["run_reference"] <= 0.5, survival
