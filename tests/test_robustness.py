"""``task=robustness``: scenarios (declared event terms) x speeds on a published policy, end to end."""

from __future__ import annotations

import json

import pytest

from conftest import REPO, cassie_xml, run_cli

POLICY = REPO / "policies" / "run_reference.pt"


def test_pushes_that_topple_and_pushes_that_do_not(reference_library, tmp_path):
    """run_reference.pt at 1 m/s: no push (force 0) changes nothing against the plain scenario;
    1500 N for 0.2 s (300 N s, ~9 m/s on 33 kg) topples it from behind and from the side. The
    table, the plot and summary.json are written."""
    out = tmp_path / "rob"
    proc = run_cli("task=robustness", f"checkpoint={POLICY}", "robustness.speeds=[1.0]", "robustness.episodes=2",
                   "robustness.steps=100", "robustness.scenarios.push.grid={push: {force: [0, 1500], direction_deg: [0, 90]}}",
                   "robustness.scenarios.push.terms.push.params.time=1.0",
                   "robustness.scenarios.push.terms.push.params.duration=0.2", "~robustness.scenarios.friction",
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


@pytest.mark.parametrize("override, message", [
    ("+robustness.scenarios.push.grid.push.forse=[1]", "forse"),
    ("+robustness.scenarios.push.grid.pusj={force: [1]}", "no term 'pusj'"),
    ("robustness.scenarios.push.terms.push.func=psh", "psh"),
    ("robustness.speeds=[]", "robustness.speeds is empty"),
])
def test_a_bad_scenario_is_one_line(tmp_path, override, message):
    proc = run_cli("task=robustness", f"checkpoint={POLICY}", override, f"hydra.run.dir={tmp_path / 'r'}")
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and message in lines[0], lines
