# Forward grounded running (paper §IV-D1): alternating single stances.
defaults:
  - /schema/maneuver/run@_here_
  - _self_

name: run
knots: 20                   # collocation points per mode (N)
speed: ${param:speed,2.0}   # v_des, m/s (average over the cycle)
steps: ${param:steps,2}     # single stances per cycle
stance_duration: [0.27, 0.5]   # s: cycles of 0.54-1.0 s like the paper's references
heading_tol_deg: 3.0        # θ_tol
mirror_tol_deg: 2.0         # θ_mirror
periodic_velocity: true     # ours: v_x(m,N) = v_x(m,1), v_y mirrored, so the cycle loops
