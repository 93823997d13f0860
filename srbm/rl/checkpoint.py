"""Training checkpoints on disk: tensors and plain data only, never pickled objects.

A checkpoint a user is handed (``task=eval checkpoint=…``, ``resume=…``) is loaded with
``torch.load(weights_only=True)``: tensors, dicts, lists, strings and numbers come back, and any
other object in the file is refused before it is built, so a crafted file cannot run code. What
is saved is made plain first (NumPy scalars become Python numbers) so that it loads that way.
"""

from __future__ import annotations

import datetime

import io
import json
import pickle
import zipfile
from pathlib import Path
from typing import Any

import torch

from srbm.errors import ConfigError, FileProblem
from srbm.io import atomic_write_bytes, json_default

CHECKPOINT = "checkpoint.pt"
CHECKPOINT_FORMAT = 1


def plain(obj: Any) -> Any:
    """Tensors kept; NumPy values and paths turned into Python numbers, lists and strings."""
    if isinstance(obj, torch.Tensor):
        return obj
    if isinstance(obj, dict):
        return {k: plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if obj is None or type(obj) in (bool, int, float, str):  # exactly: np.float64 is a float subclass
        return obj
    return json.loads(json.dumps(obj, default=json_default))


def resolve_checkpoint(path: str | Path) -> Path:
    path = Path(path).expanduser()
    if path.is_dir():
        path = path / CHECKPOINT
    if not path.is_file():
        raise ConfigError(f"no checkpoint at {path}")
    return path


def save_checkpoint(path: str | Path, state: dict[str, Any]) -> Path:
    buf = io.BytesIO()
    torch.save(plain(dict(state, format=CHECKPOINT_FORMAT)), buf)
    return atomic_write_bytes(path, buf.getvalue())


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    path = resolve_checkpoint(path)
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        raise FileProblem(f"{path} holds objects other than tensors and plain data; refused "
                          "(loading it could run code)") from None
    except (RuntimeError, EOFError, OSError, ValueError, zipfile.BadZipFile) as exc:
        raise FileProblem(f"{path} is truncated or not a torch checkpoint ({type(exc).__name__})") from None
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise FileProblem(f"{path} is not an srbm training checkpoint (format {CHECKPOINT_FORMAT})")
    return state


TRAINING_ONLY = ("optimizer", "torch_rng", "metrics")


def published_state(state: dict[str, Any], source: str) -> dict[str, Any]:
    """``state`` without the keys only a resumed training needs, with a ``published`` record."""
    out = {k: v for k, v in state.items() if k not in TRAINING_ONLY}
    rows = state.get("metrics") or []
    last = rows[-1] if rows else {}
    out["published"] = {
        "source": source,
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "iteration": state.get("iteration"),
        "env_steps": state.get("env_steps"),
        "wall_time_s": state.get("wall_time_s"),
        "final_mean_episode_length": last.get("mean_episode_length"),
    }
    return out
