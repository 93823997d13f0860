"""``train.ablate_terms``: the reward config with the named terms' weights set to 0."""

from __future__ import annotations

import copy
from typing import Any, Iterable, Mapping

from srbm.errors import ConfigError


def ablate(reward: Mapping[str, Any], names: Iterable[str] | None) -> dict[str, Any]:
    """A copy of the plain reward config ``reward`` with the weights of ``names`` set to 0
    (zero-weight terms stay declared and are skipped, :mod:`srbm.env.rewards`)."""
    out = copy.deepcopy(dict(reward))
    terms = out.get("terms") or {}
    names = list(names or [])
    for name in names:
        if name not in terms:
            raise ConfigError(f"train.ablate_terms: the {out.get('name')!r} reward has no term {name!r} "
                              f"(terms: {', '.join(terms)})")
        terms[name]["weight"] = 0.0
    if names and not any(float(t.get("weight") or 0.0) != 0.0 for t in terms.values()):
        raise ConfigError("train.ablate_terms removes every reward term")
    return out
