import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_CASSIE = REPO.parent / "shared" / "models" / "cassie" / "cassie.xml"


def cassie_xml() -> Path:
    env = os.environ.get("SRBM_CASSIE_MJCF")
    return Path(env) if env else SHARED_CASSIE


@pytest.fixture(scope="session")
def cassie_mjcf() -> Path:
    path = cassie_xml()
    assert path.is_file(), f"Cassie model not found at {path} (set SRBM_CASSIE_MJCF)"
    return path


@pytest.fixture(scope="session")
def compose():
    """Compose the app's config with overrides, like the CLI (``srbm.config.compose``)."""
    from srbm.config import compose as compose_config

    yield lambda *overrides: compose_config(overrides)


@pytest.fixture(scope="module")
def model(cassie_mjcf):
    """The Cassie MuJoCo model (a module may define its own)."""
    from srbm.robot_model import load_model

    return load_model(cassie_mjcf)


@pytest.fixture(scope="module")
def retargeter(model):
    """The full-body retargeting with its default settings."""
    from srbm.fullbody import RetargetConfig, Retargeter

    return Retargeter(model, RetargetConfig())


@pytest.fixture(scope="module")
def solve(compose):
    """Solve a maneuver config (overrides as on the command line) once per module; the converged
    trajectory."""
    from srbm.tasks.maneuver_config import build_problem

    cache = {}

    def _solve(*overrides):
        if overrides not in cache:
            result = build_problem(compose(*overrides)).solve()
            assert result.converged, result.status
            cache[overrides] = result.trajectory
        return cache[overrides]

    return _solve


def run_cli(*args: str, cwd: Path | None = None, timeout: float = 300):
    import subprocess

    env = dict(os.environ, HYDRA_FULL_ERROR="0", OMP_NUM_THREADS="1", RERUN_ANALYTICS="0")
    return subprocess.run([sys.executable, "-m", "srbm", *args], cwd=cwd or REPO, env=env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="session")
def reference_library(tmp_path_factory) -> Path:
    """A small running library with full-body states (0.5-2.0 m/s), built once per session under
    tmp: RL tests take their references from it, never from the repository's outputs/."""
    root = tmp_path_factory.mktemp("reference")
    proc = run_cli("library=run_speeds", "library.values=[0.5,1.0,1.5,2.0]", f"library.dir={root / 'lib'}",
                   "output.recording=false", "output.plots=false", f"hydra.run.dir={root / 'job'}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    return root / "lib"


@pytest.fixture(scope="session")
def turn_libraries(reference_library, tmp_path_factory) -> dict[str, str]:
    """The joined +90° and -90° turn libraries (conf/library/joined_turn*_speeds.yaml) at 1.5 and
    2.0 m/s, joined to the session's running library: ``env.turns.libraries``' names (left, right)
    -> directory."""
    return _build_turn_libraries(reference_library, tmp_path_factory.mktemp("turns"), "[1.5,2.0]",
                                 left="joined_turn_speeds", right="joined_turn_right_speeds")


def _build_turn_libraries(reference_library: Path, root: Path, values: str, **names: str) -> dict[str, str]:
    """Each of ``names`` (side -> library config) built at ``values`` under ``root``, joined to
    the session's running library: side -> directory."""
    out = {}
    for side, name in names.items():
        proc = run_cli(f"library={name}", f"library.values={values}", f"library.dir={root / name}",
                       f"reference.dir={reference_library}", "output.recording=false", "output.plots=false",
                       f"hydra.run.dir={root / ('job_' + name)}", timeout=600)
        assert proc.returncode == 0, proc.stderr[-3000:]
        out[side] = str(root / name)
    return out


@pytest.fixture(scope="session")
def speed_change_libraries(reference_library, tmp_path_factory) -> list[str]:
    """Joined speed changes (conf/library/speed_changes.yaml) into 1.0 m/s from 1.5 and 2.0 m/s,
    and into 2.0 m/s from 1.0 and 1.5 m/s, joined to the session's running library:
    ``env.command.transitions``' directories."""
    root = tmp_path_factory.mktemp("speed_changes")
    out = []
    for end, starts in (("1.0", "[1.5,2.0]"), ("2.0", "[1.0,1.5]")):
        name = f"speed_change_to_{end}"
        proc = run_cli("library=speed_changes", f"end_speed={end}", f"library.values={starts}",
                       f"library.dir={root / name}", f"reference.dir={reference_library}", "output.recording=false",
                       "output.plots=false", f"hydra.run.dir={root / ('job_' + name)}", timeout=600)
        assert proc.returncode == 0, proc.stderr[-3000:]
        out.append(str(root / name))
    return out


@pytest.fixture(scope="session")
def low_friction_turn_libraries(reference_library, tmp_path_factory) -> dict[str, str]:
    """The joined +90° and -90° turns solved within mu = 0.3 (conf/library/joined_turn_low_friction*
    _speeds.yaml), the ones the published turn policy trained on, at 1.5 m/s, joined to the
    session's running library: ``env.turns.libraries``' names (left, right) -> directory."""
    return _build_turn_libraries(reference_library, tmp_path_factory.mktemp("low_friction_turns"), "[1.5]",
                                 left="joined_turn_low_friction_speeds", right="joined_turn_low_friction_right_speeds")
