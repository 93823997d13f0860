"""`task=library` (``python -m srbm library=run_speeds``): a warm-started, resumable sweep.

Entries are solved in order; each starts from its converged neighbour (primal and dual values,
with IPOPT options that keep the warm start). An entry that fails warm is retried cold; one
that still fails is recorded as failed with its status and the sweep goes on. After every
entry the trajectory and then the index are written atomically, so a kill at any moment
loses no finished entry; running the same command again skips the finished ones.
"""

from __future__ import annotations

import shutil
import sys
import time
import uuid
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from srbm import checks
from srbm.errors import FileProblem
from srbm.io import atomic_write_json, atomic_write_text, remove_dead_writers_temp_files
from srbm.library import INDEX, Library, config_hash, entry_problem, read_index
from srbm.robot_model import RobotModel, default_robot_model
from srbm.lock import directory_lock
from srbm.tasks import TASKS, ConfigError
from srbm.tasks.fullbody import FullBodyStep, fullbody_identity
from srbm.tasks.maneuver_config import build_problem
from srbm.to.verify import verify, worst_violation


def sweep_values(lib_cfg) -> list[float]:
    if lib_cfg.get("values") is not None and len(lib_cfg["values"]) == 0:
        raise ConfigError("library.values=[] leaves nothing to solve: give values, or null for start, stop and step")
    if lib_cfg.get("values"):
        values = [float(v) for v in lib_cfg["values"]]
    else:
        start, stop, step = (lib_cfg.get(k) for k in ("start", "stop", "step"))
        if None in (start, stop, step) or step <= 0:
            raise ConfigError("library needs `values: [...]` or `start`, `stop` and a positive `step`")
        checks.check_sweep_values(str(lib_cfg.get("parameter")), [start, stop, step])
        if stop < start:
            raise ConfigError(f"library.stop={stop} is below library.start={start}")
        count = int(np.floor((stop - start) / step + 1e-9)) + 1
        if count > checks.MAX_LIBRARY_ENTRIES:
            raise ConfigError(f"library start={start}, stop={stop}, step={step} makes {count} entries "
                              f"(at most {checks.MAX_LIBRARY_ENTRIES})")
        values = [round(start + i * step, 10) for i in range(count)]
    checks.check_sweep_values(str(lib_cfg.get("parameter")), values)
    if len(set(values)) != len(values):
        raise ConfigError(f"library values repeat: {values}")
    return values


def library_dir(cfg: DictConfig) -> Path:
    from hydra.utils import get_original_cwd

    directory = Path(cfg.library.dir)
    if not directory.is_absolute():
        try:
            directory = Path(get_original_cwd()) / directory
        except ValueError:  # not under a Hydra run (tests calling the function directly)
            directory = directory.resolve()
    return directory


def identity(cfg: DictConfig, values) -> dict:
    """What must match for a re-run to resume an existing library instead of clashing with it."""
    ident = {"maneuver": OmegaConf.to_container(cfg.maneuver, resolve=True),
             "parameter": cfg.library.parameter, "values": list(values),
             "constraints": OmegaConf.to_container(cfg.constraints, resolve=True),
             # robot.limits (the numbers of the beyond-the-paper terms) enter through the constraints
             # and maneuver blocks they fill, so libraries built before they moved there still resume
             "robot": {k: v for k, v in OmegaConf.to_container(cfg.robot, resolve=True).items()
                       if k not in ("mjcf", "model", "limits")}}
    # the full-body description: only when not the default robot's, so libraries built before still resume
    model = (OmegaConf.to_container(cfg.robot, resolve=True) or {}).get("model")
    if model is not None and RobotModel.from_plain(model).to_plain() != default_robot_model().to_plain():
        ident["robot_model"] = RobotModel.from_plain(model).to_plain()
    # timing (issue 14): only when not the defaults, so libraries built before still resume
    if cfg.library.get("durations") is not None:
        ident["durations"] = OmegaConf.to_container(cfg.library.durations, resolve=True)
    objective = OmegaConf.to_container(cfg.objective, resolve=True) if cfg.get("objective") else {}
    if objective.get("term", "force_squared_integral") != "force_squared_integral":
        ident["objective"] = objective
    fullbody = fullbody_identity(cfg)
    if fullbody is not None:
        ident["fullbody"] = fullbody
    return ident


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


@TASKS.register("library")
def library_task(cfg: DictConfig, out_dir: Path) -> dict:
    lib = cfg.library
    if lib is None or not lib.get("parameter"):
        raise ConfigError("task=library needs a library config, e.g. library=run_speeds")
    values = sweep_values(lib)
    directory = library_dir(cfg)
    problem = build_problem(cfg)
    names = problem.maneuver.parameter_names
    if not any(n.split(".", 1)[1] == lib.parameter for n in names):
        raise ConfigError(f"{cfg.maneuver.name!r} cannot be swept over {lib.parameter!r}; "
                          f"its sweepable parameters: {sorted({n.split('.', 1)[1] for n in names})}")
    for value in values:
        _entry_durations(problem, lib, value)  # a bad duration schedule fails before any solve
    ident = identity(cfg, values)
    with directory_lock(directory, timeout_s=float(lib.get("lock_timeout_s", 600.0))):
        return _build_locked(cfg, out_dir, lib, values, directory, problem, ident)


def _build_locked(cfg: DictConfig, out_dir: Path, lib, values, directory: Path, problem, ident: dict) -> dict:
    if bool(lib.get("overwrite", False)):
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
        "name": lib.name, "maneuver": cfg.maneuver.name, "parameter": lib.parameter, "values": values,
        "identity": ident, "entries": [], "created": time.strftime("%Y-%m-%dT%H:%M:%S")}
    index["config_hash"] = config_hash(ident)
    (directory / "entries").mkdir(parents=True, exist_ok=True)
    for folder in (directory, directory / "entries"):
        remove_dead_writers_temp_files(folder)  # half-written files of a killed run; their entries are redone
    atomic_write_text(directory / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))
    redo = _invalid_entries(directory, index)
    if redo:
        index["entries"] = [e for e in index["entries"] if e["index"] not in redo]
        for i, why in sorted(redo.items()):
            print(f"srbm: re-solving entry {i}: {why}", file=sys.stderr)
    done = {e["index"]: e for e in index["entries"]}
    entries_before = len(done)

    from tqdm import tqdm

    fullbody = FullBodyStep(cfg)
    warm = _last_warm(directory, index)
    bar = tqdm(total=len(values), initial=entries_before, desc=f"library {lib.name}", unit="entry", dynamic_ncols=True)
    t_start = time.perf_counter()
    try:
        for i, value in enumerate(values):
            if i in done:
                record = done[i]
                if record["converged"]:
                    warm = _read_warm(directory, record) or warm
                continue
            record, warm_next = _solve_entry(problem, directory, lib, i, value, warm, index["config_hash"], fullbody)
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
    if cfg.output.plots:
        _plot_library(library, directory)
    if cfg.output.recording:
        _record_library(library, directory, robot=fullbody.model if fullbody.enabled else False)
    atomic_write_json(out_dir / "summary.json", summary)
    print(f"library {lib.name}: {summary['converged']}/{summary['entries']} converged"
          + (f", failed: {summary['failed_values']}" if summary["failed_values"] else "")
          + (f", {summary['feasible']} feasible for {fullbody.robot.name}" if summary["feasible"] is not None else "")
          + (f" (infeasible, not served: {summary['infeasible_values']})" if summary["infeasible_values"] else "")
          + f"; {summary['solved_this_run']} solved this run in {wall:.1f} s "
          f"({summary['iterations_this_run']} iterations); -> {directory}")
    return summary


def _entry_durations(problem, lib, value: float) -> dict | None:
    """The library's duration schedule at ``value`` (mode -> (min, max)), checked against the problem."""
    if lib.get("durations") is None:
        return None
    from srbm.to.problem import scheduled_durations

    try:
        durations = scheduled_durations(OmegaConf.to_container(lib.durations, resolve=True), value)
        problem.duration_bounds(durations)
    except ValueError as exc:
        raise ConfigError(f"library.durations: {exc}") from None
    return durations


def _solve_entry(problem, directory: Path, lib, i: int, value: float, warm, lib_hash: str,
                 fullbody: FullBodyStep):
    attempts = []
    result = None
    for use_warm in ([True, False] if (warm is not None and lib.get("warm_start", True)) else [False]):
        result = problem.solve({lib.parameter: value}, warm=warm if use_warm else None,
                               meta={"library": lib.name, "entry": i, "library_config_hash": lib_hash},
                               durations=_entry_durations(problem, lib, value))
        worst = worst_violation(verify(result.trajectory))
        ok = result.converged and worst <= 1e-6
        attempts.append({"warm_start": use_warm, "status": result.status, "iterations": result.iterations,
                         "solve_time_s": result.solve_time, "check_violation": worst, "converged": ok})
        if ok or not lib.get("retry_cold", True):
            break
    last = attempts[-1]
    name = _entry_name(i, lib.parameter, value)
    record = {"index": i, "value": value, "status": last["status"], "converged": last["converged"],
              "iterations": sum(a["iterations"] for a in attempts),
              "solve_time_s": sum(a["solve_time_s"] for a in attempts), "warm_start": last["warm_start"],
              "check_violation": last["check_violation"], "file": None, "attempts": attempts}
    if not last["converged"]:
        return record, None
    t0 = time.perf_counter()
    result.trajectory, kinematics = fullbody.apply(result.trajectory)
    record["retarget_time_s"] = time.perf_counter() - t0
    record["kinematics"] = kinematics
    record["feasible"] = None if kinematics is None else bool(kinematics["feasible"])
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
