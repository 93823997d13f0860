# @package robustness
# Issue 28: what costs a policy its tracking on Jiminy. Each scenario closes one difference between
# the two Cassie models (docs/jiminy.md, "What the map does not close"), on top of the run's
# randomization, so that its row against `jiminy` says what that difference costs:
#   python -m srbm task=robustness checkpoint=policies/run_reference.pt env/sim=jiminy robustness=sim_gap
# Jiminy's closures take the MuJoCo model's values (env.jiminy.match: srbm/env/jiminy_sim.py,
# MUJOCO_MATCHES). The heel spring has no Jiminy joint, so that difference is closed the other way:
# MuJoCo (env.backend=mujoco, the same settings otherwise) with its heel springs 10x stiffer
# (deflections a tenth: nearly Jiminy's rigid rod end).
defaults:
  - /schema/robustness/robustness@_here_
  - _self_

speeds: [0.5, 1.0, 2.0, 3.0, 3.5]
episodes: 6
record: false
scenarios:
  jiminy: {}                                              # the zero-shot setting
  rotor_inertia: {env: {jiminy: {match: [rotor_inertia]}}}   # cassie.xml's 0.012-0.093 kg m^2, not 0.2
  masses: {env: {jiminy: {match: [masses]}}}              # cassie.xml's bodies: 33.31 kg, its inertias
  joint_damping: {env: {jiminy: {match: [joint_damping]}}}   # the tarsus' 0.1 N m s/rad
  no_derating: {env: {jiminy: {motor_velocity_limit: false}}}  # constant torque limits, as MuJoCo
  # compliant contact instead of hard constraints: cassie.xml's solref time constant 0.005 s under
  # 33 kg, shared by a foot's 4 points, k = m / tc^2 / 4 = 3.3e5 N/m per point. Its damping
  # (2 m / tc / 4 = 3.3e3 N s/m), and Jiminy's default 2e3, tip the robot over within 0.5 s: the
  # explicit Euler step (0.5 ms) is unstable on the light toe link. 300 N s/m is stable.
  soft_contact: {env: {jiminy: {contacts: {model: spring_damper, stiffness: 3.3e5, damping: 300.0}}}}
  all_parameters:                                         # the four above together
    env: {jiminy: {match: [rotor_inertia, masses, joint_damping], motor_velocity_limit: false}}
  # the contact points on cassie.xml's foot capsules: a 0.16 m line (the bottom of each capsule)
  # instead of the toe mesh's bounding-box corners (0.18 m x 0.027 m); Jiminy's contact model
  capsule_contact: {env: {jiminy: {match: [contact]}}}
  all_matched:                                            # every closure that runs stably (not soft_contact)
    env: {jiminy: {match: [rotor_inertia, masses, joint_damping, contact], motor_velocity_limit: false}}
  # both engines with the randomization at its nominal values and one friction for both (the
  # models' own: MuJoCo 1.0, Jiminy 0.5): does the gap depend on the draws?
  jiminy_nominal:
    terms: &nominal_terms
      policy_rate: {func: policy_rate, params: {range: [1.0, 1.0]}}
      joint_damping: {func: joint_damping, params: {range: [1.0, 1.0]}}
      joint_mass: {func: body_mass, params: {range: [1.0, 1.0]}}
      ground_friction: {func: ground_friction, params: {range: [0.7, 0.7]}}
  mujoco_nominal:
    env: {backend: mujoco}
    terms: *nominal_terms
  mujoco: {env: {backend: mujoco}}                        # the same policy and draws on MuJoCo
  mujoco_stiff_heel:
    env: {backend: mujoco}
    terms:
      heel_spring: {func: joint_stiffness, params: {range: [10.0, 10.0], joints: [left-heel-spring, right-heel-spring]}}
