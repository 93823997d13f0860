"""A command schedule as event terms: ``task=eval``'s ``train.eval.commands`` (issue 24).

    python -m srbm task=eval checkpoint=policies/run_turn.pt speed=2.0 \
        'train.eval.commands=[{at: 1.0, turn: 90}, {at: 6.0, speed: 1.0}]'

Each command is a mapping with ``at`` (episode time, s) and one of

* ``turn``: a turn by that many degrees (+ left), the ``turn`` event (:mod:`srbm.env.turns`);
* ``speed``: a step of the commanded speed to that value (m/s), the ``speed_step`` event
  (:mod:`srbm.env.commands`).

:func:`schedule_terms` compiles them into interval event terms, added to the run's randomization
group like a robustness scenario's terms (:func:`srbm.rl.robustness.scenario_randomization`).
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from srbm.errors import ConfigError

COMMANDS = {                     # the command's key -> (event func, its param)
    "turn": ("turn", "angle"),
    "speed": ("speed_step", "to"),
}


def schedule_terms(commands: Sequence[Mapping[str, Any]] | None, where: str = "train.eval.commands") -> dict[str, Any]:
    """``{"command_<k>": {func, mode: interval, params: {time, ...}}}`` for each command, in order;
    a ConfigError (one line) for a command that is not ``{at, turn}`` or ``{at, speed}``."""
    terms: dict[str, Any] = {}
    for k, command in enumerate(commands or []):
        if not isinstance(command, Mapping):
            raise ConfigError(f"{where}[{k}]={command!r}: a command is a mapping, e.g. {{at: 1.0, turn: 90}}")
        kinds = [key for key in command if key in COMMANDS]
        unknown = sorted(set(command) - set(COMMANDS) - {"at"})
        if unknown:
            raise ConfigError(f"{where}[{k}]: unknown key {unknown[0]!r} (at, {', '.join(COMMANDS)})")
        if len(kinds) != 1 or "at" not in command:
            raise ConfigError(f"{where}[{k}]={dict(command)}: give `at` and one of {', '.join(COMMANDS)}")
        func, param = COMMANDS[kinds[0]]
        try:
            at, value = float(command["at"]), float(command[kinds[0]])
        except (TypeError, ValueError):
            raise ConfigError(f"{where}[{k}]={dict(command)}: `at` and `{kinds[0]}` are numbers") from None
        if at < 0:
            raise ConfigError(f"{where}[{k}]: at={at:g} s is before the episode starts")
        terms[f"command_{k}"] = {"func": func, "mode": "interval", "params": {"time": at, param: value}}
    return terms


def with_terms(randomization: Mapping[str, Any] | None, terms: Mapping[str, Any], label: str) -> dict[str, Any]:
    """A copy of the randomization group with ``terms`` added (a term of the same name replaced),
    named ``<its name>+<label>``."""
    import copy

    out = copy.deepcopy(dict(randomization or {}))
    out["terms"] = {**dict(out.get("terms") or {}), **copy.deepcopy(dict(terms))}
    out["name"] = f"{out.get('name', 'none')}+{label}"
    return out


def with_schedule(randomization: Mapping[str, Any] | None, terms: Mapping[str, Any]) -> dict[str, Any]:
    """The randomization group with the schedule's terms added (nothing added: a copy)."""
    import copy

    return with_terms(randomization, terms, "commands") if terms else copy.deepcopy(dict(randomization or {}))


def _times(terms: Mapping[str, Any]) -> list[float]:
    return [float(t["params"]["time"]) for t in terms.values()
            if (t.get("mode") == "interval" and (t.get("params") or {}).get("time") is not None)]


def disturbance_time(terms: Mapping[str, Any]) -> float | None:
    """The earliest ``time`` param of the interval terms (when a disturbance or command starts), or None."""
    times = _times(terms)
    return min(times) if times else None


def last_command_time(terms: Mapping[str, Any]) -> float | None:
    """The latest ``time`` param of the interval terms (the schedule's last command), or None."""
    times = _times(terms)
    return max(times) if times else None
