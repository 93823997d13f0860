"""Reliability and security (issue #11): no code from files, no silent loss, no failure that
looks like a success. One test per defect found, then a fuzz test over the schemas' fields.

Most cases run the CLI's own code path in-process (``srbm.app.execute`` on a config composed
by Hydra), which prints the same one-line errors and returns the same exit codes as
``python -m srbm``; the cases that need a process of their own (locks between processes,
environment variables read at start-up) run the real CLI.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from conftest import REPO, cassie_xml
from srbm import Library, Trajectory
from srbm.app import execute, non_finite
from srbm.errors import FileProblem
from srbm.io import remove_dead_writers_temp_files
from srbm.lock import directory_lock
from srbm.rl.checkpoint import load_checkpoint, save_checkpoint
from srbm.to.verify import failures, verify, worst_violation

QUIET = ["output.recording=false", "output.plots=false"]
TINY_LIB = ["library=run_speeds", "library.values=[1.0,1.2]", "maneuver.knots=6", *QUIET]


def run(compose, capsys, out_dir: Path, *overrides: str):
    """``(exit code, summary, stderr)`` of the CLI's code path on a composed config."""
    cfg = compose(*overrides)
    out_dir.mkdir(parents=True, exist_ok=True)
    code, summary = execute(cfg, out_dir)
    err = capsys.readouterr().err
    return code, summary, err


def error_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("srbm: ") and "error" in line
            or line.startswith(("srbm: not converged", "srbm: busy", "srbm: infeasible"))]


@pytest.fixture(scope="module")
def tiny_library(tmp_path_factory, request):
    """Two running entries (1.0 and 1.2 m/s, N=6), built once through the library task."""
    from hydra import compose as hydra_compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    root = tmp_path_factory.mktemp("tinylib")
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        cfg = hydra_compose(config_name="config", overrides=[*TINY_LIB, f"library.dir={root / 'lib'}"])
    GlobalHydra.instance().clear()
    code, _ = execute(cfg, root / "job")
    assert code == 0
    return root / "lib"


def copy_library(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    (dst / ".lock").unlink(missing_ok=True)
    return dst


# ---------------------------------------------------------------------- 1. checkpoints
class _RunsCode:
    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_a_crafted_checkpoint_is_refused_without_running_its_code(tmp_path, compose, capsys, tiny_library):
    marker = tmp_path / "pwned"
    evil = tmp_path / "checkpoint.pt"
    torch.save({"format": 1, "models": {}, "payload": _RunsCode(marker)}, evil)
    with pytest.raises(FileProblem, match="refused"):
        load_checkpoint(evil)
    code, _, err = run(compose, capsys, tmp_path / "eval", "task=eval", f"checkpoint={evil}",
                       f"reference.dir={tiny_library}", f"robot.mjcf={cassie_xml()}")
    assert code == 5 and len(error_lines(err)) == 1 and str(evil) in err
    # (no evaluation: the tiny library serves none of train.eval.speeds, a config error checked first)
    code, _, err = run(compose, capsys, tmp_path / "train", "task=train", f"resume={tmp_path}", "train.eval.every=-1",
                       f"reference.dir={tiny_library}", f"robot.mjcf={cassie_xml()}")
    assert code == 5
    assert not marker.exists()


def test_a_truncated_checkpoint_is_one_line_and_a_good_one_loads_without_pickle(tmp_path):
    good = save_checkpoint(tmp_path / "checkpoint.pt", {
        "iteration": 3, "models": {"w": torch.ones(2, 3)}, "metrics": [{"loss": np.float64(0.5), "it": np.int64(3)}],
        "torch_rng": torch.get_rng_state()})
    state = torch.load(good, weights_only=True)  # plain data only: loads with weights_only
    assert state["metrics"] == [{"loss": 0.5, "it": 3}] and torch.equal(state["models"]["w"], torch.ones(2, 3))
    assert load_checkpoint(tmp_path)["iteration"] == 3
    cut = tmp_path / "cut" / "checkpoint.pt"
    cut.parent.mkdir()
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(FileProblem, match="truncated"):
        load_checkpoint(cut)


# ---------------------------------------------------------------------- 2. concurrent writers
def test_a_second_library_writer_names_the_holder(tmp_path, compose, capsys):
    lib = tmp_path / "lib"
    with directory_lock(lib):
        code, _, err = run(compose, capsys, tmp_path / "job", *TINY_LIB, f"library.dir={lib}",
                           "library.lock_timeout_s=0")
    assert code == 6 and f"pid {os.getpid()}" in err
    assert not (lib / "index.json").exists()


def test_a_holder_that_has_not_written_its_details_is_another_process(tmp_path):
    """Two runs starting together: the second can read the lock before the first has written who
    it is (an empty file); it says "another process", not "pid None on None"."""
    import fcntl

    from srbm.errors import Busy

    lock = tmp_path / "lib" / ".lock"
    lock.parent.mkdir()
    with open(lock, "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        with pytest.raises(Busy, match="being written by another process;"):
            with directory_lock(lock.parent, timeout_s=0):
                pass


def test_concurrent_library_builds_lose_nothing(tmp_path):
    """The multirun of the issue: two configs, one directory, at the same time. One builds;
    the other waits for the lock and is then refused (another config); the library is whole."""
    lib = tmp_path / "lib"
    env = dict(os.environ, OMP_NUM_THREADS="1", HYDRA_FULL_ERROR="0")
    base = [sys.executable, "-m", "srbm", "library=run_speeds", "library.values=[1.0,1.2,1.4]",
            f"library.dir={lib}", *QUIET]
    procs = [subprocess.Popen([*base, f"maneuver.knots={k}", f"hydra.run.dir={tmp_path / f'job{k}'}"],
                              cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for k in (6, 8)]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    codes = sorted(code for code, _ in results)
    assert codes == [0, 2], results
    loser = next(err for code, err in results if code == 2)
    assert "another config" in loser
    index = json.loads((lib / "index.json").read_text())
    winner = 6 if results[0][0] == 0 else 8
    assert index["identity"]["maneuver"]["knots"] == winner
    library = Library.load(lib)
    assert len(library) == 3
    for i in range(3):
        tr = library.entry(i)
        assert tr.num_knots == 2 * winner and not failures(tr)


def test_temp_files_of_live_writers_survive_a_cleanup(tmp_path):
    live = tmp_path / f".index.json.{os.getpid()}.abc123.tmp"
    dead_pid = 2 ** 22 + 12345  # above the kernel's pid_max default: no such process
    dead = tmp_path / f".001_speed=0.1.npz.{dead_pid}.x1y2z3.tmp"
    old_style = tmp_path / ".index.json.q9w8e7.tmp"
    for f in (live, dead, old_style):
        f.write_text("partial")
    removed = remove_dead_writers_temp_files(tmp_path)
    assert sorted(removed) == sorted([dead, old_style]) and live.exists()


def test_run_directories_are_unique_per_process(tmp_path):
    env = dict(os.environ, OMP_NUM_THREADS="1", HYDRA_FULL_ERROR="0")
    cmd = [sys.executable, "-m", "srbm", "maneuver=run", "maneuver.knots=6", *QUIET]
    procs = [subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
             for _ in range(2)]
    results = [(p.wait(timeout=300), p.stderr.read().decode()[-2000:]) for p in procs]
    assert [code for code, _ in results] == [0, 0], results
    dirs = sorted(tmp_path.glob("outputs/solve/*/*"))
    assert len(dirs) == 2 and all((d / "summary.json").is_file() for d in dirs)


# ---------------------------------------------------------------------- 3. failures that looked like successes
def test_a_non_converged_solve_exits_3_and_writes_only_its_summary(tmp_path, compose, capsys):
    out = tmp_path / "job"
    code, _, err = run(compose, capsys, out, "maneuver.knots=6", "solver.ipopt.max_iter=2", *QUIET)
    assert code == 3 and len(error_lines(err)) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["converged"] is False and "Maximum_Iterations" in summary["reason"]
    assert not (out / "trajectory.npz").exists()


def test_nan_violations_are_failures_not_zero(tiny_library):
    tr = Library.load(tiny_library).entry(0)
    assert worst_violation(verify(tr)) < 1e-6
    tr.p[3, 0] = np.nan
    checks = verify(tr)
    assert worst_violation(checks) == math.inf and "finite" in failures(tr)
    assert worst_violation({"a": 0.0, "b": float("nan")}) == math.inf   # max(0.0, nan) would be 0.0
    assert non_finite({"ok": 1.0, "runs": [{"loss": float("nan")}]}) == "runs.0.loss"


# ---------------------------------------------------------------------- 4.-5. edges and physics: one-line config errors
@pytest.mark.parametrize("overrides, words", [
    (["maneuver=run", "speed=nan"], "maneuver.speed=nan"),
    (["maneuver=run", "steps=0"], "maneuver.steps=0"),
    (["robot.mu=-1"], "robot.mu=-1"),
    (["robot.force_max=0"], "robot.force_max=0"),
    (["yaw=1e9"], "maneuver.yaw="),
    (["constraints=[]"], "mode_duration"),
    (["maneuver.knots=1"], "maneuver.knots=1"),
    (["maneuver.liftoff_duration=[0.5,0.1]"], "liftoff_duration"),
    (["maneuver.knots=100000"], "maneuver.knots"),
    (["library=run_speeds", "library.values=[1.0,nan]", "library.dir=LIB"], "must be a finite number"),
    (["library=run_speeds", "library.step=1e-9", "library.dir=LIB"], "library"),
], ids=lambda v: v[0] if isinstance(v, list) else None)
def test_bad_solve_values_are_one_line_config_errors(tmp_path, compose, capsys, overrides, words):
    overrides = [o.replace("LIB", str(tmp_path / "lib")) for o in overrides]
    code, _, err = run(compose, capsys, tmp_path / "job", *overrides, *QUIET)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and words in lines[0], err


@pytest.mark.parametrize("overrides, words", [
    (["randomization.terms.policy_rate.params.range=[0.0,0.0]"], "policy_rate.params.range"),
    (["randomization.terms.policy_rate.params.range=[nan,nan]"], "policy_rate.params.range"),
    (["randomization.terms.joint_mass.params.range=[0.0,1.5]"], "joint_mass.params.range"),
    (["randomization.terms.ground_friction.params.range=[-1.0,0.5]"], "ground_friction.params.range"),
    (["randomization.terms.joint_damping.params.range=[2.0,1.0]"], "joint_damping.params.range"),
    (["env.command.speed_range=[0.1,3.5]"], "wider than"),
    (["env.command.speed=9.0"], "outside"),
    (["env.command.focus_range=[0.5,3.0]"], "focus_range"),
    (["env.command.focus_range=[1.0,1.1]", "env.command.focus_fraction=1.5"], "focus_fraction"),
    (["env.rates.policy_hz=0"], "env.rates.policy_hz"),
    (["speed=1.3000000001"], "outside"),
], ids=lambda v: v[0] if isinstance(v, list) else None)
def test_bad_rl_values_are_one_line_config_errors(tmp_path, compose, capsys, tiny_library, overrides, words):
    code, _, err = run(compose, capsys, tmp_path / "job", "task=rollout", f"reference.dir={tiny_library}",
                       f"robot.mjcf={cassie_xml()}", *overrides)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and words in lines[0], err


def test_library_reference_just_above_its_top_value(tiny_library):
    lib = Library.load(tiny_library)
    top = lib.entry(1)
    for value in (sum([0.1] * 12), 1.2 + 1e-10):  # 1.2000000000000002: float sums overshoot
        ref = lib.interpolate(value)
        assert np.array_equal(ref.p, top.p)
        lib.reference(speed=value).at(0.3)
    with pytest.raises(ValueError, match="outside"):
        lib.interpolate(1.2 + 1e-6)
    with pytest.raises(ValueError, match="outside"):
        lib.interpolate(float("nan"))


# ---------------------------------------------------------------------- 6.-7. files: corrupt, mismatched, stale
def test_corrupt_and_mismatched_library_files(tmp_path, compose, capsys, tiny_library):
    lib = copy_library(tiny_library, tmp_path / "lib")
    entries = sorted(p for p in (lib / "entries").glob("*.npz") if not p.name.endswith(".warm.npz"))
    # an entry copied in from the other speed, a truncated entry... (and a corrupt warm start)
    shutil.copy(entries[1], entries[0])
    with pytest.raises(FileProblem, match="index lists speed=1.0"):
        Library.load(lib).entry(0)
    entries[1].write_bytes(entries[1].read_bytes()[:200])
    with pytest.raises(FileProblem, match="corrupt"):
        Library.load(lib).entry(1)
    for warm in (lib / "entries").glob("*.warm.npz"):
        warm.write_bytes(b"not an npz")
    # ...are re-solved by a re-run, which says so
    code, summary, err = run(compose, capsys, tmp_path / "job", *TINY_LIB, f"library.dir={lib}")
    assert code == 0 and set(summary["resolved"]) == {"0", "1"} and "re-solving entry 0" in err
    index = json.loads((lib / "index.json").read_text())
    assert {e["index"]: e.get("resolved_because", "") for e in index["entries"]}[0].endswith("speed=1.0")
    fresh = Library.load(lib)
    assert [fresh.entry(i).meta["parameters"]["0.speed"] for i in range(2)] == [1.0, 1.2]
    # a corrupt index is a one-line file error naming it
    (lib / "index.json").write_text('{"entries": [')
    with pytest.raises(FileProblem, match="index.json"):
        Library.load(lib)
    code, _, err = run(compose, capsys, tmp_path / "job2", *TINY_LIB, f"library.dir={lib}")
    assert code == 5 and "index.json" in error_lines(err)[0]


def test_overwrite_leaves_nothing_of_the_old_library(tmp_path, compose, capsys):
    lib = tmp_path / "lib"
    base = ["library=run_speeds", "maneuver.knots=6", "output.recording=false", f"library.dir={lib}"]
    assert run(compose, capsys, tmp_path / "a", *base, "library.values=[1.0,1.2,1.4]")[0] == 0
    assert len(list((lib / "grf").glob("*.png"))) == 3
    code, summary, _ = run(compose, capsys, tmp_path / "b", *base, "library.values=[2.0]", "library.overwrite=true")
    assert code == 0 and summary["converged"] == 1
    assert [p.name for p in (lib / "grf").glob("*.png")] == ["000.png"]
    assert sorted(p.name for p in (lib / "entries").iterdir()) == ["000_speed=2.npz", "000_speed=2.warm.npz"]
    # the same config with overwrite=true resumes (an interrupted overwrite build loses nothing)
    code, summary, _ = run(compose, capsys, tmp_path / "c", *base, "library.values=[2.0]", "library.overwrite=true")
    assert code == 0 and summary["solved_this_run"] == 0 and summary["converged"] == 1


def test_a_missing_model_file_is_one_line(tmp_path, compose, capsys, tiny_library):
    code, _, err = run(compose, capsys, tmp_path / "job", "task=rollout", f"reference.dir={tiny_library}",
                       "robot.mjcf=/nonexistent/cassie.xml")
    assert code == 5 and "/nonexistent/cassie.xml" in error_lines(err)[0]


def test_rerun_off_is_respected_not_a_crash(tmp_path):
    out = tmp_path / "job"
    env = dict(os.environ, RERUN="off", OMP_NUM_THREADS="1", HYDRA_FULL_ERROR="0")
    proc = subprocess.run([sys.executable, "-m", "srbm", "maneuver.knots=6", "output.plots=false",
                           f"hydra.run.dir={out}"], cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr and "RERUN=off" in proc.stderr
    assert (out / "trajectory.npz").is_file() and not (out / "recording.rrd").exists()
    assert "recording.rrd" not in json.loads((out / "summary.json").read_text())["written"]


# ---------------------------------------------------------------------- fuzz: random overrides from the schemas
def fuzz_fields() -> list[tuple[str, list[str]]]:
    """(field, context overrides) for every numeric field of the robot, maneuver, constraint,
    library, env and randomization schemas."""
    import dataclasses

    from srbm.config import RobotConfig
    from srbm.env.schema import EnvConfig
    from srbm.to.constraints import CONSTRAINTS
    from srbm.to.maneuvers import SEGMENTS

    def numeric(cls, prefix=""):
        out = []
        for f in dataclasses.fields(cls):
            if dataclasses.is_dataclass(f.default_factory if f.default_factory is not dataclasses.MISSING else None):
                out += numeric(f.default_factory, f"{prefix}{f.name}.")
            elif f.type in (float, int, "float", "int", "Optional[float]", "Optional[int]"):
                out.append(prefix + f.name)
        return out

    solve = ["maneuver.knots=6", "solver.ipopt.max_iter=60", *QUIET]
    fields = [(f"robot.{n}", solve) for n in numeric(RobotConfig)]
    for kind, seg in SEGMENTS.items():
        for f in dataclasses.fields(seg.Settings):
            fields.append((f"maneuver.{f.name}", [f"maneuver={kind}", *solve]))
    for name, term in CONSTRAINTS.items():
        if name in ("leg_length", "leg_cone", "friction_cone", "max_force", "max_yank", "angular_velocity",
                    "footstep", "mode_duration"):
            fields += [(f"constraints.{name}.{f.name}", solve) for f in dataclasses.fields(term)
                       if f.type in (float, "float")]
    lib = ["library=run_speeds", "library.start=1.0", "library.stop=1.2", "library.step=0.1", "maneuver.knots=6",
           "solver.ipopt.max_iter=60", *QUIET]
    fields += [(f"library.{n}", lib) for n in ("start", "stop", "step")]
    rl = ["task=rollout", "env.episode_steps=3"]
    fields += [(f"env.{n}", rl) for n in numeric(EnvConfig)]
    fields += [(f"randomization.terms.{t}.params.range", rl)
               for t in ("policy_rate", "joint_damping", "joint_mass", "ground_friction")]
    return fields


FUZZ_VALUES = ["0", "-1", "nan", "inf", "-inf", "1e9", "1e-9", "0.5", "3", "[nan,1.0]", "[1.0,0.5]", "abc"]


def test_fuzz_random_overrides_give_success_or_one_line(tmp_path, compose, capsys, tiny_library, monkeypatch):
    monkeypatch.chdir(tmp_path)      # MuJoCo writes MUJOCO_LOG.TXT into the working directory
    rng = np.random.default_rng(11)
    fields = fuzz_fields()
    assert len(fields) > 40
    outcomes = {}
    for case in range(36):
        field, context = fields[rng.integers(len(fields))]
        value = FUZZ_VALUES[rng.integers(len(FUZZ_VALUES))]
        if field.endswith(".range") and not value.startswith("["):
            value = f"[{value},{FUZZ_VALUES[rng.integers(8)]}]"
        overrides = [*(o for o in context if o.split("=")[0] != field), f"{field}={value}",
                     f"reference.dir={tiny_library}", f"robot.mjcf={cassie_xml()}"]
        if "library=run_speeds" in context:
            overrides.append(f"library.dir={tmp_path / f'lib{case}'}")
        try:
            cfg = compose(*overrides)
        except Exception as exc:  # Hydra refuses the value while composing: its own one-line message
            assert "Traceback" not in str(exc)
            outcomes[f"{field}={value}"] = "refused by Hydra"
            continue
        out = tmp_path / f"job{case}"
        code, summary = execute(cfg, out)   # anything but an SrbmError escapes and fails the test
        err = capsys.readouterr().err
        assert code in (0, 2, 3, 4, 5), (overrides, code, err)
        if code == 0:
            assert non_finite(summary) is None, overrides
            if (out / "trajectory.npz").is_file():
                tr = Trajectory.load(out / "trajectory.npz")
                assert np.all(np.isfinite(tr.p)) and not failures(tr), overrides
        else:
            assert len(error_lines(err)) == 1 and "Traceback" not in err, (overrides, err)
        outcomes[f"{field}={value}"] = code
    assert set(outcomes.values()) & {2} and set(outcomes.values()) & {0}, outcomes
