"""Building a trajectory library (:mod:`srbm.library` reads one): a warm-started, resumable sweep.

Entries are solved in order; each starts from its converged neighbour (primal and dual values,
with IPOPT options that keep the warm start). An entry that fails warm is retried cold; one
that still fails is recorded as failed with its status and the sweep goes on. After every
entry the trajectory and then the index are written atomically, so a kill at any moment
loses no finished entry; running the same command again skips the finished ones.

Everything here takes plain data: a :class:`LibraryBuild`, a built
:class:`~srbm.to.problem.ManeuverProblem` and, optionally, a factory of the full-body step.
``task=library`` (:mod:`srbm.tasks.library`) turns the composed config into these; a test or a
bench builds them directly.
"""

from __future__ import annotations

import shutil
import sys
import time
import uuid
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from srbm import checks
from srbm.errors import ConfigError, FileProblem
from srbm.io import atomic_write_json, atomic_write_text, remove_dead_writers_temp_files
from srbm.library import INDEX, Library, config_hash, entry_problem, read_index
from srbm.lock import directory_lock
from srbm.robot_model import READ_THROUGH_ENV, RobotModel, default_robot_model
from srbm.to.verify import verify, worst_violation


@dataclass(frozen=True)
class LibraryBuild:
    """What a build needs besides the problem: the library's settings as plain data."""

    name: str
    parameter: str                       # an NLP parameter of the maneuver (speed, angle, height, yaw)
    maneuver: str                        # the maneuver's name (the index records it)
    values: list[float]                  # :func:`sweep_values`
    directory: Path                      # where the library lives (absolute)
    identity: dict                       # :func:`library_identity`: what a re-run must match to resume
    config_yaml: str                     # the composed config, written beside the index as config.yaml
    durations: dict | None = None        # the duration schedule (``library.durations``), plain; None: the maneuver's
    # a joined maneuver's running state at an entry's value (srbm.gait_join.GaitJoin: NLP
    # parameters and the full-body start); None: the maneuver joins nothing
    joins: Callable[[float], Any] | None = None
    warm_start: bool = True
    retry_cold: bool = True
    overwrite: bool = False
    lock_timeout_s: float = 600.0
    plots: bool = True
    recording: bool = True


class NoFullBody:
    """The full-body step switched off: entries keep the SRBM trajectory and get no verdict."""

    enabled = False
    robot = model = None

    def apply(self, tr, initial_qpos=None):
        return tr, None


def sweep_values(lib: Mapping[str, Any]) -> list[float]:
    """The values of a library config (``values``, or ``start``/``stop``/``step``, stop inclusive)."""
    if lib.get("values") is not None and len(lib["values"]) == 0:
        raise ConfigError("library.values=[] leaves nothing to solve: give values, or null for start, stop and step")
    if lib.get("values"):
        values = [float(v) for v in lib["values"]]
    else:
        start, stop, step = (lib.get(k) for k in ("start", "stop", "step"))
        if None in (start, stop, step) or step <= 0:
            raise ConfigError("library needs `values: [...]` or `start`, `stop` and a positive `step`")
        checks.check_sweep_values(str(lib.get("parameter")), [start, stop, step])
        if stop < start:
            raise ConfigError(f"library.stop={stop} is below library.start={start}")
        count = int(np.floor((stop - start) / step + 1e-9)) + 1
        if count > checks.MAX_LIBRARY_ENTRIES:
            raise ConfigError(f"library start={start}, stop={stop}, step={step} makes {count} entries "
                              f"(at most {checks.MAX_LIBRARY_ENTRIES})")
        values = [round(start + i * step, 10) for i in range(count)]
    checks.check_sweep_values(str(lib.get("parameter")), values)
    if len(set(values)) != len(values):
        raise ConfigError(f"library values repeat: {values}")
    return values


def library_identity(config: Mapping[str, Any], values, fullbody: dict | None = None,
                     join: dict | None = None) -> dict:
    """What must match for a re-run to resume an existing library instead of clashing with it.

    ``config`` is the plain composed config (its ``maneuver``, ``library``, ``constraints``,
    ``robot`` and ``objective`` groups); ``fullbody`` the full-body settings that change the
    stored entries (None when the step is off); ``join`` the running library a joined maneuver
    joins (srbm.gait_join.RunningJoins.identity; None: it joins none)."""
    robot = config["robot"]
    ident = {"maneuver": config["maneuver"],
             "parameter": config["library"]["parameter"], "values": list(values),
             "constraints": config["constraints"],
             # robot.limits (the numbers of the beyond-the-paper terms) enter through the constraints
             # and maneuver blocks they fill, so libraries built before they moved there still resume
             "robot": {k: v for k, v in robot.items() if k not in ("mjcf", "model", "limits")}}
    # the full-body description: only when not the default robot's, so libraries built before still
    # resume; without what only the env reads (READ_THROUGH_ENV: the PD loop, the start noise)
    model = (robot or {}).get("model")
    if model is not None and RobotModel.from_plain(model).to_plain() != default_robot_model().to_plain():
        ident["robot_model"] = {k: v for k, v in RobotModel.from_plain(model).to_plain().items()
                                if k not in READ_THROUGH_ENV}
    # timing (issue 14): only when not the defaults, so libraries built before still resume
    if config["library"].get("durations") is not None:
        ident["durations"] = config["library"]["durations"]
    objective = config.get("objective") or {}
    if objective.get("term", "force_squared_integral") != "force_squared_integral":
        ident["objective"] = objective
    if fullbody is not None:
        ident["fullbody"] = fullbody
    if join is not None:
        ident["join"] = join
    return ident


def entry_durations(problem, schedule: dict | None, value: float) -> dict | None:
    """The duration schedule at ``value`` (mode -> (min, max)), checked against the problem."""
    if schedule is None:
        return None
    from srbm.to.problem import scheduled_durations

    try:
        durations = scheduled_durations(schedule, value)
        problem.duration_bounds(durations)
    except ValueError as exc:
        raise ConfigError(f"library.durations: {exc}") from None
    return durations


def build_library(build: LibraryBuild, problem, out_dir: Path,
                  make_fullbody: Callable[[], Any] | None = None) -> dict:
    """Solve the library's missing entries under its directory's lock; the summary (also written
    to ``out_dir/summary.json``). ``make_fullbody`` builds the full-body step once the lock is
    held (an object with ``enabled``, ``robot``, ``model`` and ``apply(trajectory)``, as
    :class:`srbm.tasks.fullbody.FullBodyStep`); None: :class:`NoFullBody`."""
    with directory_lock(build.directory, timeout_s=build.lock_timeout_s):
        return _build_locked(build, problem, Path(out_dir), make_fullbody or NoFullBody)


def _load_index(directory: Path, ident: dict) -> dict | None:
    """The existing index to resume, None to start afresh; refuses another config's library."""
    index_file = directory / INDEX
    if not index_file.is_file():
        return None
    try:
        index = read_index(index_file)
    except FileProblem as exc:
        raise FileProblem(f"{exc}; pass library.overwrite=true to rebuild the library") from None
    if index.get("identity") != ident:
        raise ConfigError(f"{directory} holds a library built from another config; "
                          "choose another library.dir or pass library.overwrite=true")
    return index


def _clear_library(directory: Path) -> None:
    """``overwrite=true``: nothing of the old library may survive (entries, plots, recording)."""
    for name in ("entries", "grf"):
        shutil.rmtree(directory / name, ignore_errors=True)
    for name in (INDEX, "com_traces.png", "library.rrd", "config.yaml", "gait_timing.png", "gait_timing.json"):
        (directory / name).unlink(missing_ok=True)


def _invalid_entries(directory: Path, index: dict) -> dict[int, str]:
    """Finished records whose files are missing, corrupt or belong to another entry or config."""
    bad = {}
    for record in index["entries"]:
        if record.get("converged"):
            problem = entry_problem(directory, record, index)
            if problem:
                bad[record["index"]] = problem
    return bad


def _entry_name(i: int, parameter: str, value: float) -> str:
    return f"{i:03d}_{parameter}={value:g}"


def _build_locked(build: LibraryBuild, problem, out_dir: Path, make_fullbody: Callable[[], Any]) -> dict:
    directory, ident, values = build.directory, build.identity, build.values
    if build.overwrite:
        # replace another config's (or an unreadable) library: nothing of it survives; the same
        # config's library resumes, so an interrupted overwrite build loses nothing finished
        try:
            index = _load_index(directory, ident)
        except (ConfigError, FileProblem):
            index = None
        if index is None:
            _clear_library(directory)
    else:
        index = _load_index(directory, ident)
    index = index or {
        "name": build.name, "maneuver": build.maneuver, "parameter": build.parameter, "values": values,
        "identity": ident, "entries": [], "created": time.strftime("%Y-%m-%dT%H:%M:%S")}
    index["config_hash"] = config_hash(ident)
    (directory / "entries").mkdir(parents=True, exist_ok=True)
    for folder in (directory, directory / "entries"):
        remove_dead_writers_temp_files(folder)  # half-written files of a killed run; their entries are redone
    atomic_write_text(directory / "config.yaml", build.config_yaml)
    redo = _invalid_entries(directory, index)
    if redo:
        index["entries"] = [e for e in index["entries"] if e["index"] not in redo]
        for i, why in sorted(redo.items()):
            print(f"srbm: re-solving entry {i}: {why}", file=sys.stderr)
    done = {e["index"]: e for e in index["entries"]}
    entries_before = len(done)

    from tqdm import tqdm

    fullbody = make_fullbody()
    warm = _last_warm(directory, index)
    bar = tqdm(total=len(values), initial=entries_before, desc=f"library {build.name}", unit="entry",
               dynamic_ncols=True)
    t_start = time.perf_counter()
    try:
        for i, value in enumerate(values):
            if i in done:
                record = done[i]
                if record["converged"]:
                    warm = _read_warm(directory, record) or warm
                continue
            record, warm_next = _solve_entry(problem, build, i, value, warm, index["config_hash"], fullbody)
            if i in redo:
                record["resolved_because"] = redo[i]
            if warm_next is not None:
                warm = warm_next
            index["entries"].append(record)
            index["entries"].sort(key=lambda e: e["index"])
            atomic_write_json(directory / INDEX, index)
            bar.update(1)
            n_ok = sum(e["converged"] for e in index["entries"])
            bar.set_postfix(converged=n_ok, failed=len(index["entries"]) - n_ok, iters=record["iterations"])
    finally:
        bar.close()
    wall = time.perf_counter() - t_start
    library = Library.load(directory)
    summary = _summarise(library, index, wall, set(done))
    summary["resolved"] = {str(i): why for i, why in sorted(redo.items())}
    if build.plots:
        _plot_library(library, directory)
    if build.recording:
        _record_library(library, directory, robot=fullbody.model if fullbody.enabled else False)
    atomic_write_json(out_dir / "summary.json", summary)
    print(f"library {build.name}: {summary['converged']}/{summary['entries']} converged"
          + (f", failed: {summary['failed_values']}" if summary["failed_values"] else "")
          + (f", {summary['feasible']} feasible for {fullbody.robot.name}" if summary["feasible"] is not None else "")
          + (f" (infeasible, not served: {summary['infeasible_values']})" if summary["infeasible_values"] else "")
          + f"; {summary['solved_this_run']} solved this run in {wall:.1f} s "
          f"({summary['iterations_this_run']} iterations); -> {directory}")
    return summary


def _solve_entry(problem, build: LibraryBuild, i: int, value: float, warm, lib_hash: str, fullbody):
    attempts = []
    result = None
    join = build.joins(value) if build.joins is not None else None
    overrides = {build.parameter: value, **(join.parameters() if join is not None else {})}
    for use_warm in ([True, False] if (warm is not None and build.warm_start) else [False]):
        result = problem.solve(overrides, warm=warm if use_warm else None,
                               meta={"library": build.name, "entry": i, "library_config_hash": lib_hash},
                               durations=entry_durations(problem, build.durations, value))
        worst = worst_violation(verify(result.trajectory))
        ok = result.converged and worst <= 1e-6
        attempts.append({"warm_start": use_warm, "status": result.status, "iterations": result.iterations,
                         "solve_time_s": result.solve_time, "check_violation": worst, "converged": ok})
        if ok or not build.retry_cold:
            break
    last = attempts[-1]
    name = _entry_name(i, build.parameter, value)
    record = {"index": i, "value": value, "status": last["status"], "converged": last["converged"],
              "iterations": sum(a["iterations"] for a in attempts),
              "solve_time_s": sum(a["solve_time_s"] for a in attempts), "warm_start": last["warm_start"],
              "check_violation": last["check_violation"], "file": None, "attempts": attempts}
    if not last["converged"]:
        return record, None
    t0 = time.perf_counter()
    result.trajectory, kinematics = fullbody.apply(result.trajectory, initial_qpos=None if join is None else join.qpos)
    record["retarget_time_s"] = time.perf_counter() - t0
    record["kinematics"] = kinematics
    record["feasible"] = None if kinematics is None else bool(kinematics["feasible"])
    directory = build.directory
    result.trajectory.save(directory / "entries" / f"{name}.npz")
    warm_file = directory / "entries" / f"{name}.warm.npz"
    _save_warm(warm_file, result)
    record["file"] = f"entries/{name}.npz"
    record["warm_file"] = f"entries/{name}.warm.npz"
    return record, {"x": result.x, "lam_g": result.lam_g, "lam_x": result.lam_x}


def _save_warm(path: Path, result) -> None:
    import io as _io

    from srbm.io import atomic_write_bytes

    buf = _io.BytesIO()
    np.savez(buf, x=result.x, lam_g=result.lam_g, lam_x=result.lam_x)
    atomic_write_bytes(path, buf.getvalue())


def _read_warm(directory: Path, record: dict):
    path = directory / record.get("warm_file", "") if record.get("warm_file") else None
    if path is None or not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: np.asarray(data[k], dtype=float) for k in ("x", "lam_g", "lam_x")}
    except Exception as exc:  # a corrupt warm start only costs a cold solve
        print(f"srbm: ignoring the warm start {path}: unreadable ({type(exc).__name__}); solving cold",
              file=sys.stderr)
        return None


def _last_warm(directory: Path, index: dict):
    good = [e for e in index["entries"] if e["converged"]]
    return _read_warm(directory, good[-1]) if good else None


def _summarise(library: Library, index: dict, wall: float, done_before: set[int]) -> dict:
    entries = index["entries"]
    this_run = [e for e in entries if e["index"] not in done_before]
    return {"library": library.name, "directory": str(library.path), "maneuver": library.maneuver,
            "parameter": library.parameter, "entries": len(index["values"]), "finished": len(entries),
            "converged": sum(e["converged"] for e in entries),
            "failed_values": [e["value"] for e in entries if not e["converged"]],
            "failed_status": {str(e["value"]): e["status"] for e in entries if not e["converged"]},
            "feasible": (sum(bool(e.get("feasible")) for e in entries)
                         if any(e.get("kinematics") for e in entries) else None),
            "infeasible_values": [e["value"] for e in entries if e.get("feasible") is False],
            "infeasible_reason": {str(e["value"]): e["kinematics"]["reason"] for e in entries
                                  if e.get("feasible") is False},
            "retarget_time_s": sum(e.get("retarget_time_s") or 0.0 for e in this_run),
            "solve_time_s": sum(e.get("solve_time_s") or 0.0 for e in this_run),
            "solved_this_run": len(this_run), "iterations_this_run": sum(e["iterations"] for e in this_run),
            "wall_time_s": wall, "warm_entries": sum(e["warm_start"] for e in entries),
            # over the entries that count (a failed entry's NaN violation is why it failed)
            "max_check_violation": worst_violation({str(e["index"]): e["check_violation"] or 0.0
                                                    for e in entries if e["converged"]})
            if any(e["converged"] for e in entries) else None}


def _plot_library(library: Library, directory: Path) -> None:
    from srbm.viz.plots import plot_com_traces, plot_grf

    if not len(library):
        return
    labels = [f"{library.parameter}={v:g}" for v in library.parameters]
    plot_com_traces(library.entries(), labels, directory / "com_traces.png")
    from srbm.viz.plots import gait_timing, plot_gait_timing

    timing = gait_timing(library.entries(), library.parameters, library.parameter)
    atomic_write_json(directory / "gait_timing.json", timing)
    plot_gait_timing(timing, directory / "gait_timing.png")
    (directory / "grf").mkdir(exist_ok=True)
    for i, tr in enumerate(library.entries()):
        target = directory / "grf" / f"{i:03d}.png"
        source = library.entry_file(i)
        if not target.exists() or target.stat().st_mtime < source.stat().st_mtime:  # a re-solved entry
            plot_grf(tr, target)
            import matplotlib.pyplot as plt

            plt.close("all")


def _record_library(library: Library, directory: Path, robot=None) -> None:
    from srbm.viz.rerun_trajectory import record_library

    if len(library):
        record_library(library.entries(), [f"{library.parameter}={v:g}" for v in library.parameters],
                       directory / "library.rrd", recording_id=str(uuid.uuid4()), title=f"library {library.name}",
                       robot=robot)
