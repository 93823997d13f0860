"""Visualisation of SRBM trajectories: Rerun recordings and matplotlib figures.

Rerun (``srbm.viz.rerun_trajectory``) is for looking at a maneuver in 3-D; matplotlib
(``srbm.viz.plots``) writes the paper-style PNG figures (GRF plots, a library of CoM traces,
state plots). Both only read :class:`srbm.trajectory.Trajectory`.
"""

from srbm.viz.plots import (make_com_traces_figure, make_grf_figure, make_states_figure,
                            plot_com_traces, plot_grf, plot_states)
from srbm.viz.rerun_trajectory import (library_blueprint, log_library, log_trajectory,
                                       record_library, record_trajectory, trajectory_blueprint)

__all__ = [
    "library_blueprint", "log_library", "log_trajectory", "make_com_traces_figure",
    "make_grf_figure", "make_states_figure", "plot_com_traces", "plot_grf", "plot_states",
    "record_library", "record_trajectory", "trajectory_blueprint",
]
