"""srbm.bench.push_timing: the gait events on hand-made traces, and a short run of the published
policy in which the push gives the CoM the speed its impulse asks for, along its direction."""

from __future__ import annotations

import json

import numpy as np

from srbm.bench import push_timing as pt


def test_stance_and_next_touchdown():
    assert [pt.stance_at(np.array(m)) for m in ([1, 0], [0, 1], [1, 1], [0, 0])] == ["left", "right", "both", "flight"]
    loaded = np.array([[1, 0], [1, 0], [0, 0], [0, 1], [1, 1]], bool)
    assert pt.next_touchdown(loaded, 1) == (3, 1)         # the right foot lands at step 3
    assert pt.next_touchdown(loaded, 4) == (4, 0)
    assert pt.next_touchdown(loaded[:3], 1) is None


def test_episode_outcome_sides():
    time = np.arange(6) * 0.025 + 0.025
    vel = np.zeros((6, 3))
    vel[2:4, 1] = -0.5                                      # moving right after the push
    left_planted = np.array([[1, 0]] * 3 + [[1, 1]] * 3, bool)
    # a push towards 270° (the robot's right) with the left foot planted: the swing foot (right) is
    # on the push's side -> inner; it lands 0.05 s after the push's step
    out = pt.episode_outcome(time, left_planted, vel, 6, 6, push_time=0.05, direction_deg=270)
    assert out["side"] == "inner" and out["stance"] == "left" and out["next_foot"] == "right"
    assert np.isclose(out["next_touchdown_s"], 0.05) and np.isclose(out["push_speed"], 0.5) and out["survived"]
    # the same trace pushed towards 90°: the left foot is on the push's side -> outer; cut short -> fell
    out = pt.episode_outcome(time, left_planted, vel, 4, 6, push_time=0.05, direction_deg=90)
    assert out["side"] == "outer" and not out["survived"]


def test_cli_on_the_published_policy(tmp_path, reference_library):
    out, png = tmp_path / "push.json", tmp_path / "push.png"
    code = pt.main(["policies/run_robust.pt", f"reference.dir={reference_library}", "termination=lenient",
                    "--speed", "1.0", "--direction", "90", "--time", "1.0", "--episodes", "3", "--steps", "60",
                    "--out", str(out), "--plot", str(png)])
    assert code == 0 and png.stat().st_size > 0
    rows = json.loads(out.read_text())["episodes"]
    assert len(rows) == 3 and all(r["pushed"] for r in rows)
    # 200 N for 0.1 s on a 33 kg robot: 0.6 m/s towards +y, less what the stance foot takes back
    assert all(0.3 < r["push_speed"] < 1.5 for r in rows), [r["push_speed"] for r in rows]
