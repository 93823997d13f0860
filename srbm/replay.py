"""`python -m srbm.replay PATH [--no-view]`: open a recording in Rerun's viewer.

PATH may be a ``.rrd`` file, a job directory (its recording.rrd), a trajectory ``.npz`` or a
library directory; a trajectory or library without a recording gets one first. ``--no-view``
only writes the recording (headless machines); ``rerun FILE.rrd`` opens one directly.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

from srbm.library import INDEX, Library
from srbm.trajectory import Trajectory


def recording_for(path: Path) -> Path:
    from srbm.viz.rerun_trajectory import record_library, record_trajectory

    if path.suffix == ".rrd":
        if not path.is_file():
            raise FileNotFoundError(f"{path} does not exist")
        return path
    if (path / INDEX).is_file():
        target = path / "library.rrd"
        if not target.is_file():
            lib = Library.load(path)
            record_library(lib.entries(), [f"{lib.parameter}={v:g}" for v in lib.parameters], target)
        return target
    if path.is_dir() and (path / "recording.rrd").is_file():
        return path / "recording.rrd"
    npz = path / "trajectory.npz" if path.is_dir() else path
    if npz.suffix == ".npz" and npz.is_file():
        target = npz.with_suffix(".rrd") if npz.name != "trajectory.npz" else npz.parent / "recording.rrd"
        if not target.is_file():
            record_trajectory(Trajectory.load(npz), target)
        return target
    raise FileNotFoundError(f"{path}: no recording, trajectory or library there")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("path", type=Path)
    parser.add_argument("--no-view", action="store_true", help="write the recording, do not open the viewer")
    args = parser.parse_args(argv)
    try:
        rrd = recording_for(args.path)
    except FileNotFoundError as exc:
        print(f"srbm.replay: {exc}", file=sys.stderr)
        return 2
    print(rrd)
    if args.no_view:
        return 0
    viewer = shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")
    return subprocess.call([viewer, str(rrd)])


if __name__ == "__main__":
    sys.exit(main())
