"""A maneuver as a list of segments: the mode table and heading schedule they produce."""

from __future__ import annotations

from dataclasses import dataclass

from srbm.to.maneuvers.base import SEGMENTS, Segment
from srbm.to.transcription import Mode, RobotParams


@dataclass
class CompiledManeuver:
    """The segments of a maneuver with the mode table and heading schedule they produce."""

    name: str
    segments: list[Segment]
    modes: list[Mode]
    mode_ranges: list[range]
    parameter_names: list[str]

    def parameter_values(self) -> dict[str, float]:
        """The config's values; a boundary parameter (given at solve time) is NaN until then."""
        out = {}
        for seg in self.segments:
            out.update({f"{seg.index}.{k}": v for k, v in seg.param_values().items()})
            out.update({f"{seg.index}.{k}": float("nan") for k in seg.boundary_parameters})
        return out

    @property
    def boundary_names(self) -> list[str]:
        """The full names of the boundary parameters (``"<segment>.<name>"``), given at solve time."""
        return [f"{s.index}.{p}" for s in self.segments for p in s.boundary_parameters]

    def segment_params(self, seg: Segment, source: dict) -> dict:
        return {p: source[f"{seg.index}.{p}"] for p in (*seg.parameters, *seg.boundary_parameters)}

    def stance_bounds(self, bounds: list[tuple[float, float]], source: dict) -> list[tuple[float, float]]:
        """Per-mode duration bounds after each segment's own at the parameter values ``source``
        (:meth:`srbm.to.maneuvers.base.Segment.duration_bounds`; most keep them)."""
        out = list(bounds)
        for seg, modes in zip(self.segments, self.mode_ranges):
            own = seg.duration_bounds(self.segment_params(seg, source), [out[m] for m in modes])
            for m, b in zip(modes, own):
                out[m] = b
        return out

    def headings(self, source: dict) -> tuple[list, list]:
        """Per-mode nominal headings and per-segment start headings (floats or SX)."""
        per_mode, starts, h = [], [], 0.0
        for seg in self.segments:
            starts.append(h)
            params = self.segment_params(seg, source)
            per_mode += seg.headings(params, h)
            h = seg.end_heading(params, h)
        return per_mode, starts


def compile_maneuver(name: str, segments_cfg: list[dict], robot: RobotParams) -> CompiledManeuver:
    if not segments_cfg:
        raise ValueError(f"maneuver {name!r} has no segments")
    segments, modes, ranges, foot = [], [], [], 0
    for i, cfg in enumerate(segments_cfg):
        cfg = dict(cfg)
        kind = cfg.get("kind")
        seg = SEGMENTS.get(kind)(i, cfg, robot, foot)
        seg_modes = seg.modes()
        ranges.append(range(len(modes), len(modes) + len(seg_modes)))
        modes += seg_modes
        foot = seg.next_foot()
        segments.append(seg)
    names = [f"{s.index}.{p}" for s in segments for p in (*s.parameters, *s.boundary_parameters)]
    return CompiledManeuver(name, segments, modes, ranges, names)
