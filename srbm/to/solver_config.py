"""The solver settings' schema (``conf/solver/<name>.yaml``): plain data the NLP layer reads.

It lives beside the NLP code so that :mod:`srbm.to` needs nothing from :mod:`srbm.config` (which
registers it with Hydra's ConfigStore as ``schema/solver``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass
class SolverConfig:
    expand: bool = True          # SX expansion: ~2.4x faster than MX function evaluation here
    ipopt: dict[str, Any] = field(default_factory=dict)
    # extra IPOPT options for warm-started solves (library sweeps): keep the start point where it
    # is; IPOPT's defaults (mu_init 0.1, bound pushes 0.01) push it back into the interior.
    # Measured on a 0.1 m/s-step running sweep: 3-4 iterations per entry vs ~22 with mu_init 1e-4
    # and pushes 1e-6.
    warm_start: dict[str, Any] = field(default_factory=lambda: {
        "warm_start_init_point": "yes", "mu_init": 1.0e-7,
        "warm_start_bound_push": 1.0e-9, "warm_start_bound_frac": 1.0e-9,
        "warm_start_slack_bound_push": 1.0e-9, "warm_start_slack_bound_frac": 1.0e-9,
        "warm_start_mult_bound_push": 1.0e-9})
    backend: str = "ipopt"       # srbm.to.backends.BACKENDS: ipopt | fatrop (conf/solver/<name>.yaml)
    fatrop: dict[str, Any] = field(default_factory=dict)       # FATROP options (backend=fatrop)
    fatrop_warm_start: dict[str, Any] = field(default_factory=dict)   # extra FATROP options, warm solves
