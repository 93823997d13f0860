"""``task=publish``: a trained policy as a small file to commit and hand on.

    python -m srbm task=publish checkpoint=outputs/train/<run> out=policies/run_reference.pt
    python -m srbm task=publish checkpoint=policies/run_reference.pt out=policies/run_reference.onnx

The file is a training checkpoint without what only training needs (Adam's moments, the RNG
state, the per-iteration history): the networks, their config, the reward, and the run's whole
config (so ``task=eval checkpoint=<file>`` takes the policy's action interface from it), plus a
``published`` record of where it came from. It loads with ``torch.load(weights_only=True)``:
tensors and plain data only, as every checkpoint here.

``out`` ending in ``.onnx`` writes the deterministic policy as ONNX instead
(:mod:`srbm.rl.onnx_export`: observation normaliser inside, LSTM state as explicit inputs and
outputs), for running it without srbm or torch.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from srbm.errors import ConfigError
from srbm.tasks import TASKS

@TASKS.register("publish")
def publish_task(cfg: DictConfig, out_dir: Path) -> dict:
    from srbm.rl.checkpoint import load_checkpoint, published_state, resolve_checkpoint, save_checkpoint

    if not cfg.get("checkpoint") or not cfg.get("out"):
        raise ConfigError("task=publish needs checkpoint=RUN_DIR_OR_FILE and out=FILE.pt")
    source = resolve_checkpoint(cfg.checkpoint)
    state = published_state(load_checkpoint(source), str(source))
    out = Path(cfg.out).expanduser()
    if out.suffix.lower() == ".onnx":
        from srbm.rl.onnx_export import export_onnx

        target = export_onnx(state, out, str(source))
    else:
        target = save_checkpoint(out, state)
    size = target.stat().st_size
    print(f"srbm: published {source} -> {target} ({size / 1e6:.2f} MB, {state['env_steps']} env steps)")
    return {"task": "publish", "source": str(source), "out": str(target), "bytes": size,
            **{k: state["published"][k] for k in ("iteration", "env_steps", "wall_time_s")}}
