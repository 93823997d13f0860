"""`task=library` (``python -m srbm library=run_speeds``): a warm-started, resumable sweep.

Entries are solved in order; each starts from its converged neighbour (primal and dual values,
with IPOPT options that keep the warm start). An entry that fails warm is retried cold; one
that still fails is recorded as failed with its status and the sweep goes on. After every
entry the trajectory and then the index are written atomically, so a kill at any moment
loses no finished entry; running the same command again skips the finished ones.
"""

from __future__ import annotations

import time
import uuid
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from srbm.io import atomic_write_json, atomic_write_text
from srbm.library import INDEX, Library
from srbm.tasks import TASKS, ConfigError
from srbm.tasks.maneuver_config import build_problem
from srbm.to.verify import verify


def sweep_values(lib_cfg) -> list[float]:
    if lib_cfg.get("values"):
        values = [float(v) for v in lib_cfg["values"]]
    else:
        start, stop, step = (lib_cfg.get(k) for k in ("start", "stop", "step"))
        if None in (start, stop, step) or step <= 0:
            raise ConfigError("library needs `values: [...]` or `start`, `stop` and a positive `step`")
        count = int(np.floor((stop - start) / step + 1e-9)) + 1
        values = [round(start + i * step, 10) for i in range(count)]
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
    return {"maneuver": OmegaConf.to_container(cfg.maneuver, resolve=True),
            "parameter": cfg.library.parameter, "values": list(values),
            "constraints": OmegaConf.to_container(cfg.constraints, resolve=True),
            "robot": {k: v for k, v in OmegaConf.to_container(cfg.robot, resolve=True).items() if k != "mjcf"}}


def _load_index(directory: Path, ident: dict, overwrite: bool) -> dict | None:
    index_file = directory / INDEX
    if not index_file.is_file():
        return None
    import json

    index = json.loads(index_file.read_text())
    if index.get("identity") != ident:
        if overwrite:
            return None
        raise ConfigError(f"{directory} holds a library built from another config; "
                          "choose another library.dir or pass library.overwrite=true")
    return index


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
    ident = identity(cfg, values)
    index = _load_index(directory, ident, bool(lib.get("overwrite", False))) or {
        "name": lib.name, "maneuver": cfg.maneuver.name, "parameter": lib.parameter, "values": values,
        "identity": ident, "entries": [], "created": time.strftime("%Y-%m-%dT%H:%M:%S")}
    (directory / "entries").mkdir(parents=True, exist_ok=True)
    for stale in [*directory.glob(".*.tmp"), *(directory / "entries").glob(".*.tmp")]:
        stale.unlink(missing_ok=True)  # half-written files of a killed run; their entries are redone
    atomic_write_text(directory / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))
    done = {e["index"]: e for e in index["entries"]}
    entries_before = len(done)

    from tqdm import tqdm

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
            record, warm_next = _solve_entry(problem, directory, lib, i, value, warm)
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
    summary = _summarise(library, index, wall, entries_before)
    if cfg.output.plots:
        _plot_library(library, directory)
    if cfg.output.recording:
        _record_library(library, directory)
    atomic_write_json(out_dir / "summary.json", summary)
    print(f"library {lib.name}: {summary['converged']}/{summary['entries']} converged"
          + (f", failed: {summary['failed_values']}" if summary["failed_values"] else "")
          + f"; {summary['solved_this_run']} solved this run in {wall:.1f} s "
          f"({summary['iterations_this_run']} iterations); -> {directory}")
    return summary


def _solve_entry(problem, directory: Path, lib, i: int, value: float, warm):
    attempts = []
    result = None
    for use_warm in ([True, False] if (warm is not None and lib.get("warm_start", True)) else [False]):
        result = problem.solve({lib.parameter: value}, warm=warm if use_warm else None,
                               meta={"library": lib.name, "entry": i})
        checks = verify(result.trajectory)
        worst = max(checks.values())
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
    with np.load(path) as data:
        return {k: data[k] for k in ("x", "lam_g", "lam_x")}


def _last_warm(directory: Path, index: dict):
    good = [e for e in index["entries"] if e["converged"]]
    return _read_warm(directory, good[-1]) if good else None


def _summarise(library: Library, index: dict, wall: float, entries_before: int) -> dict:
    entries = index["entries"]
    this_run = entries[entries_before:] if entries_before else entries
    return {"library": library.name, "directory": str(library.path), "maneuver": library.maneuver,
            "parameter": library.parameter, "entries": len(index["values"]), "finished": len(entries),
            "converged": sum(e["converged"] for e in entries),
            "failed_values": [e["value"] for e in entries if not e["converged"]],
            "failed_status": {str(e["value"]): e["status"] for e in entries if not e["converged"]},
            "solved_this_run": len(this_run), "iterations_this_run": sum(e["iterations"] for e in this_run),
            "wall_time_s": wall, "warm_entries": sum(e["warm_start"] for e in entries),
            "max_check_violation": max((e["check_violation"] or 0.0) for e in entries) if entries else None}


def _plot_library(library: Library, directory: Path) -> None:
    from srbm.viz.plots import plot_com_traces, plot_grf

    if not len(library):
        return
    labels = [f"{library.parameter}={v:g}" for v in library.parameters]
    plot_com_traces(library.entries(), labels, directory / "com_traces.png")
    (directory / "grf").mkdir(exist_ok=True)
    for i, tr in enumerate(library.entries()):
        target = directory / "grf" / f"{i:03d}.png"
        if not target.exists():
            plot_grf(tr, target)
            import matplotlib.pyplot as plt

            plt.close("all")


def _record_library(library: Library, directory: Path) -> None:
    from srbm.viz.rerun_trajectory import record_library

    if len(library):
        record_library(library.entries(), [f"{library.parameter}={v:g}" for v in library.parameters],
                       directory / "library.rrd", recording_id=str(uuid.uuid4()), title=f"library {library.name}")
