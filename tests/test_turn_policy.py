"""The published turn policy (issue 24): ``policies/run_turn.pt`` turns ±90° on command, follows
speed steps and still runs straight, on the paper's simulation setting with its randomization."""

from __future__ import annotations

import json

import torch

from conftest import REPO, cassie_xml, run_cli

POLICY = REPO / "policies" / "run_turn.pt"


def test_the_published_turn_policy_turns_both_ways_and_changes_speed(reference_library,
                                                                     low_friction_turn_libraries, tmp_path):
    """``task=robustness robustness=turns`` on run_turn.pt at 1.5 m/s, 2 randomized episodes per
    row under the termination it was trained with: every +90° and -90° turn asked 1 s in
    succeeds (no fall; 2 s after the turn within 10° of the new heading and 0.25 m/s of the
    speed) and stays within 1 m of the reference path; both speed steps (1.5 -> 1.0 and
    1.0 -> 2.0 m/s, inside the session's running library) are survived and settle."""
    state = torch.load(POLICY, map_location="cpu", weights_only=True)
    assert state["published"]["env_steps"] > 40_000_000
    out = tmp_path / "turns"
    proc = run_cli("task=robustness", "robustness=turns", f"checkpoint={POLICY}", "env/sim=paper",
                   "termination=lenient", "robustness.speeds=[1.5]", "robustness.episodes=2",
                   "robustness.scenarios.step_down.speeds=[1.5]",
                   "robustness.scenarios.step_down.terms.speed_step.params.to=1.0",
                   "robustness.scenarios.step_up.speeds=[1.0]",
                   "robustness.scenarios.step_up.terms.speed_step.params.to=2.0",
                   f"env.turns.libraries.left={low_friction_turn_libraries['left']}",
                   f"env.turns.libraries.right={low_friction_turn_libraries['right']}",
                   "robustness.record=false", "train.progress=false", f"robot.mjcf={cassie_xml()}",
                   f"reference.dir={reference_library}", f"hydra.run.dir={out}", timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = {r["variant"]: r for r in json.loads((out / "summary.json").read_text())["rows"]}
    for variant in ("turn angle=90", "turn angle=-90"):
        turns = rows[variant]["turns"]
        assert turns["asked"] == 2 and turns["judged"] == 2, (variant, turns)
        assert all(v["success"] for v in turns["episodes"]), (variant, turns["episodes"])
        assert turns["max_path_deviation"] < 1.0, (variant, turns["max_path_deviation"])
    for variant in ("step_down", "step_up"):
        row = rows[variant]
        assert row["survived_fraction"] == 1.0, (variant, row)
        assert len(row["recovery_times"]) == 2 and all(t is not None and t < 3.0 for t in row["recovery_times"]), row
