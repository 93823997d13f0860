"""Libraries: warm-started sweeps, storage, resumption after SIGKILL, interpolation."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, run_cli
from srbm import Library
from srbm.to.verify import failures

SMALL = ["library=run_speeds", "library.start=1.0", "library.stop=1.4", "library.step=0.2", "maneuver.knots=6"]


@pytest.fixture(scope="module")
def small_library(tmp_path_factory):
    root = tmp_path_factory.mktemp("lib")
    proc = run_cli(*SMALL, f"library.dir={root / 'lib'}", f"hydra.run.dir={root / 'job'}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    return root / "lib", root / "job", proc


def test_library_builds_verified_entries(small_library):
    lib_dir, job, proc = small_library
    lib = Library.load(lib_dir)
    np.testing.assert_allclose(lib.parameters, [1.0, 1.2, 1.4])
    assert lib.parameter == "speed" and lib.maneuver == "run"
    for i, value in enumerate(lib.parameters):
        tr = lib.entry(i)
        assert not failures(tr), failures(tr)
        assert (tr.p[-1, 0] - tr.p[0, 0]) / tr.duration == pytest.approx(value, abs=1e-6)
    records = lib.records
    assert [r.warm_start for r in records] == [False, True, True]
    assert records[1].iterations < records[0].iterations
    summary = json.loads((job / "summary.json").read_text())
    assert summary["converged"] == 3 and summary["failed_values"] == []
    for name in ("com_traces.png", "library.rrd", "config.yaml", "grf/000.png"):
        assert (lib_dir / name).is_file(), name


def test_rerun_skips_finished_entries(small_library, tmp_path):
    lib_dir, _, _ = small_library
    before = json.loads((lib_dir / "index.json").read_text())
    proc = run_cli(*SMALL, f"library.dir={lib_dir}", f"hydra.run.dir={tmp_path}", "output.recording=false",
                   "output.plots=false")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "0 solved this run" in proc.stdout
    assert json.loads((lib_dir / "index.json").read_text())["entries"] == before["entries"]


def test_other_config_in_same_dir_is_refused(small_library, tmp_path):
    lib_dir, _, _ = small_library
    proc = run_cli(*SMALL, "robot.mu=0.9", f"library.dir={lib_dir}", f"hydra.run.dir={tmp_path}")
    assert proc.returncode != 0
    assert "built from another config" in proc.stderr and "Traceback" not in proc.stderr


def test_reference_interpolates_between_entries(small_library):
    lib = Library.load(small_library[0])
    a, b = lib.entry(0), lib.entry(1)
    exact = lib.interpolate(speed=1.0)
    np.testing.assert_array_equal(exact.p, a.p)
    np.testing.assert_array_equal(exact.t, a.t)
    mid = lib.interpolate(speed=1.1)
    np.testing.assert_allclose(mid.t, 0.5 * (a.t + b.t))
    np.testing.assert_allclose(mid.v, 0.5 * (a.v + b.v))
    np.testing.assert_allclose(np.linalg.norm(mid.q, axis=1), 1.0, atol=1e-12)
    assert mid.duration == pytest.approx(0.5 * (a.duration + b.duration))
    with pytest.raises(ValueError, match="outside"):
        lib.interpolate(speed=3.0)
    ref = lib.reference(speed=1.0)
    period = ref.period
    assert period == pytest.approx(a.duration)
    for t in (0.1, 0.37 * period):
        now, later = ref.at(t), ref.at(t + 2 * period)
        np.testing.assert_allclose(later["p"], now["p"] + 2 * (a.p[-1] - a.p[0]), atol=1e-9)
        np.testing.assert_allclose(now["p"], a.sample(t)["p"], atol=1e-9)


def test_sigkill_mid_build_then_resume_loses_and_duplicates_nothing(tmp_path):
    lib_dir = tmp_path / "lib"
    args = ["library=run_speeds", "library.start=0.5", "library.stop=2.5", "library.step=0.05", "maneuver.knots=8",
            f"library.dir={lib_dir}", "output.recording=false", "output.plots=false"]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-m", "srbm", *args, f"hydra.run.dir={tmp_path / 'a'}"], cwd=REPO,
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    index = lib_dir / "index.json"
    deadline = time.time() + 120
    finished = 0
    while time.time() < deadline and proc.poll() is None:
        if index.is_file():
            try:
                finished = len(json.loads(index.read_text())["entries"])
            except (json.JSONDecodeError, KeyError):
                pytest.fail("index.json was read half-written: writes are not atomic")
            if finished >= 3:
                break
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    total = 41
    killed_at = len(json.loads(index.read_text())["entries"])
    assert 3 <= killed_at < total, "the build was not killed mid-run"
    resumed = run_cli(*args, f"hydra.run.dir={tmp_path / 'b'}")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert f"{total - killed_at} solved this run" in resumed.stdout
    entries = json.loads(index.read_text())["entries"]
    assert sorted(e["index"] for e in entries) == list(range(total))
    lib = Library.load(lib_dir)
    np.testing.assert_allclose(lib.parameters, np.round(np.arange(0.5, 2.5001, 0.05), 10))
    on_disk = sorted(p.name for p in (lib_dir / "entries").glob("*.npz") if not p.name.endswith(".warm.npz"))
    assert on_disk == sorted(Path(r.file).name for r in lib.records)
    for i in (0, killed_at, total - 1):
        assert not failures(lib.entry(i))


def test_multirun_with_joblib_writes_one_job_and_recording_each(tmp_path):
    proc = run_cli("-m", "maneuver=run", "speed=0.5,1.0,2.0", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
                   "maneuver.knots=6", "output.plots=false", f"hydra.sweep.dir={tmp_path}", timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summaries = sorted(tmp_path.glob("*/summary.json"))
    assert len(summaries) == 3
    speeds = sorted(json.loads(s.read_text())["parameters"]["0.speed"] for s in summaries)
    assert speeds == [0.5, 1.0, 2.0]
    rerun = Path(sys.executable).parent / "rerun"
    ids = set()
    for s in summaries:
        out = subprocess.run([str(rerun), "rrd", "print", str(s.parent / "recording.rrd")], capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        ids.add(_recording_id(out.stdout + out.stderr))
    assert len(ids) == 3


def _recording_id(text: str) -> str:
    import re

    m = re.search(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}", text)
    assert m, text[:500]
    return m.group(0)


def test_plot_and_replay_commands(small_library, tmp_path):
    lib_dir = small_library[0]
    (lib_dir / "com_traces.png").unlink()
    proc = subprocess.run([sys.executable, "-m", "srbm.plot", str(lib_dir)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert (lib_dir / "com_traces.png").stat().st_size > 10_000
    npz = tmp_path / "one.npz"
    Library.load(lib_dir).entry(1).save(npz)
    proc = subprocess.run([sys.executable, "-m", "srbm.replay", str(npz), "--no-view"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    rrd = Path(proc.stdout.strip())
    assert rrd.is_file() and rrd.suffix == ".rrd"
    verify = subprocess.run([str(Path(sys.executable).parent / "rerun"), "rrd", "verify", str(rrd)], capture_output=True)
    assert verify.returncode == 0
    bad = subprocess.run([sys.executable, "-m", "srbm.plot", str(tmp_path / "nothing")], capture_output=True, text=True)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr


def test_zero_and_random_rollouts_for_every_speed_of_a_solved_library(tmp_path, compose, cassie_mjcf):
    """The environment runs 250-step episodes on references from a real (solved) library."""
    import torch

    from srbm.env import make_env

    lib_dir = tmp_path / "lib"
    proc = run_cli("library=run_speeds", "library.values=[0.1,1.8,3.5]", "maneuver.knots=8",
                   f"library.dir={lib_dir}", f"hydra.run.dir={tmp_path / 'job'}", "output.recording=false",
                   "output.plots=false")
    assert proc.returncode == 0, proc.stderr[-2000:]
    lib = Library.load(lib_dir)
    assert len(lib) == 3
    torch.set_num_threads(1)
    for speed in lib.parameters:
        cfg = compose(f"env.command.speed={speed}", "randomization=paper")
        env = make_env(cfg.env, cfg.reward, cfg.randomization, lib, mjcf=cassie_mjcf, num_envs=1, seed=1)
        for policy in (lambda td: td.set("action", torch.zeros(1, 10)), None):
            r = env.rollout(250, policy=policy, break_when_any_done=False)
            assert r.batch_size == (1, 250)
            assert torch.isfinite(r["next", "observation"]).all() and torch.isfinite(r["next", "reward"]).all()
            assert not r["next", "diverged"].any()
            np.testing.assert_allclose(r["next", "observation"][..., 41].numpy(), speed, rtol=1e-6)
