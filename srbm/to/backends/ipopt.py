"""IPOPT (MUMPS) on the NLP as built: the default backend (``solver=ipopt``, and the tuned
``solver=ipopt_fast``: the same backend with other options, conf/solver/)."""

from __future__ import annotations

from srbm.errors import ConfigError
from srbm.to.backends import BACKENDS


@BACKENDS.register("ipopt")
class IpoptBackend:
    """Uses the problem's own IPOPT handles (``ManeuverProblem._solver``: cold and warm options)."""

    name = "ipopt"

    def __init__(self, problem, solver_cfg: dict) -> None:
        self.problem = problem

    def prepare(self, warm: bool = False) -> None:
        """Create the solver object now (SX expansion, derivatives), outside any timing.

        An option IPOPT rejects is a config error (one line; IPOPT's own message on stdout
        names the option and its valid settings), not a traceback.
        """
        try:
            self.problem._solver(warm)
        except RuntimeError as exc:
            if "Invalid options" in str(exc) or "option" in str(exc).lower():
                where = "solver.ipopt" + (" / solver.warm_start" if warm else "")
                raise ConfigError(f"IPOPT rejected an option in {where} (its message above names it)") from None
            raise

    def solve(self, args: dict, warm: bool) -> tuple[dict, dict]:
        self.prepare(warm)
        solver = self.problem._solver(warm)
        sol = solver(**args)
        return sol, solver.stats()
