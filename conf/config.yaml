# srbm: `python -m srbm maneuver=spin_jump height=1.2` (see README.md).
defaults:
  - /schema/config@_here_
  - maneuver: spin_jump
  - constraints:            # paper §IV-C, one term each; drop one with ~constraints=<name>... or edit this list
      - leg_length
      - leg_cone
      - friction_cone
      - max_force
      - max_yank
      - angular_velocity
      - footstep
      - mode_duration
      - leg_workspace        # beyond the paper: the robot's hip reach, body frame (robot.limits; its YAML says why on)
      - hip_roll_torque      # beyond the paper: hip-roll motor vs the GRF's moment (its YAML says why on)
      - motor_torque         # beyond the paper: every leg motor vs the GRF, through the leg's statics (its YAML says why on)
  - objective: force_squared_integral   # the paper's ∫(|F|²+|M|²)dt | force_squared_per_time | force_squared_per_distance
  - solver: ipopt
  - fullbody: default         # retarget every solved trajectory onto the robot, judge its feasibility
  - env: locomotion           # RL side (task=rollout | train | eval): the composed robot's env
  - reward: reference         # reference | reference_free
  - termination: roadrunner    # roadrunner | apex | lenient (conf/termination/)
  - randomization: paper      # paper | none
  - train: ppo                # PPO / LSTM policy (task=train | eval | compare)
  - robustness: default       # task=robustness: scenarios x speeds (conf/robustness/)
  - robot: cassie              # last: a robot's file may override the groups above (conf/robot/h1.yaml: env)
  - _self_
  - optional library: null   # library=run_speeds | turn_speeds | spin_heights (sets task=library)

# task (solve | library | rollout | train | eval | compare | publish | robustness), seed and the other top-level keys:
# their defaults live in the schema srbm/config.py (Config).

hydra:
  job:
    chdir: false
  run:
    dir: outputs/${task}/${now:%Y-%m-%d}/${now:%H-%M-%S}_${run_label:}_${uid:}   # uid: unique per process
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}_${uid:}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
