"""`python -m srbm.plot PATH [...]`: re-draw the plots of a library or of a solved trajectory.

PATH may be a library directory (its com_traces.png and grf/NNN.png), a job directory or a
trajectory .npz (grf.png and states.png beside it).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from srbm.library import INDEX, Library
from srbm.trajectory import Trajectory


def plot_path(path: Path) -> list[Path]:
    from srbm.viz.plots import plot_com_traces, plot_grf, plot_states

    written = []
    if (path / INDEX).is_file():
        lib = Library.load(path)
        labels = [f"{lib.parameter}={v:g}" for v in lib.parameters]
        written.append(path / "com_traces.png")
        plot_com_traces(lib.entries(), labels, written[-1])
        (path / "grf").mkdir(exist_ok=True)
        for i, tr in enumerate(lib.entries()):
            written.append(path / "grf" / f"{i:03d}.png")
            plot_grf(tr, written[-1])
        return written
    npz = path / "trajectory.npz" if path.is_dir() else path
    if not npz.is_file():
        raise FileNotFoundError(f"{path}: neither a library directory nor a trajectory")
    tr = Trajectory.load(npz)
    for name, fn in (("grf.png", plot_grf), ("states.png", plot_states)):
        written.append(npz.parent / name)
        fn(tr, written[-1])
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="+", type=Path)
    args = parser.parse_args(argv)
    for path in args.paths:
        try:
            for out in plot_path(path):
                print(out)
        except FileNotFoundError as exc:
            print(f"srbm.plot: {exc}", file=sys.stderr)
            return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
