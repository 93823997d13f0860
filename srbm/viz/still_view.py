"""A blueprint that opens a rollout recording at its last frame, paused, from a chosen camera.

The recordings of `task=eval` and `task=robustness` play in a loop (their blueprints,
:func:`srbm.viz.rerun_trajectory.viewer_blueprint`), which is what a person watching wants; a
screenshot of one moment (mid-turn, say) wants the time cursor held. A recording cut at that
moment (`env.episode_steps`) opened beside this blueprint shows it: the time panel follows the
newest data, so the cursor rests on the last frame, and the 3-D view looks at ``target`` from
``target + offset``. The viewer takes one of the two blueprints, the recording's or this one, as
they arrive: when it shows the looping one, open it again. ::

    python -m srbm.viz.still_view OUT.rbl --app srbm_robustness --entity robustness --target 4.0,1.3,0.5
    rerun RECORDING.rrd OUT.rbl

(``--app``: the recording's application id; ``srbm_robustness`` for `task=robustness`, ``srbm``
for `task=eval`.) docs/turns.md's mid-turn picture was taken so.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import rerun.blueprint as rrb


def still_blueprint(entity: str, target, offset, side_offset: float = 1.0, timeline: str = "time") -> rrb.Blueprint:
    """The rollout's 3-D view (as :func:`srbm.viz.rerun_rollout.rollout_blueprint`'s, without the
    plots), the camera at ``target + offset`` looking at ``target``, the time panel following."""
    target = [float(v) for v in target]
    eye = rrb.EyeControls3D(kind="Orbital", position=[t + float(o) for t, o in zip(target, offset)],
                            look_target=target, eye_up=(0.0, 0.0, 1.0))
    view = rrb.Spatial3DView(origin=entity, name=f"robot and its SRBM reference ({side_offset:g} m to its left)",
                             background=(245, 245, 240),
                             line_grid=rrb.LineGrid3D(visible=True, spacing=0.25), eye_controls=eye)
    return rrb.Blueprint(view, rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
                         rrb.TimePanel(state="expanded", timeline=timeline, play_state="Following", loop_mode="Off"))


def _vector(text: str) -> list[float]:
    values = [float(v) for v in text.split(",")]
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"{text!r}: three numbers x,y,z")
    return values


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path, help="the blueprint file to write (.rbl)")
    ap.add_argument("--app", default="srbm_robustness", help="the recording's application id")
    ap.add_argument("--entity", default="robustness", help="the rollout's entity (robustness, rollout)")
    ap.add_argument("--target", type=_vector, default=[0.0, 0.5, 0.6], help="x,y,z the camera looks at (m)")
    ap.add_argument("--offset", type=_vector, default=[-2.6, -3.6, 2.2], help="x,y,z of the camera from it (m)")
    ap.add_argument("--side", type=float, default=1.0, help="the recording's reference offset to the robot's left (m)")
    a = ap.parse_args(argv)
    still_blueprint(a.entity, a.target, a.offset, a.side).save(a.app, str(a.out))
    print(a.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
