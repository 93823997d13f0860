# @package env
# A second simulator (issue 28): the same environment (observation, actions, rewards,
# terminations) on Jiminy's Cassie, gym_jiminy_zoo's URDF on Pinocchio, built independently of
# cassie.xml. `env/sim=jiminy` picks it; it needs the jiminy extra (pip install -e '.[jiminy]').
# The PD loop runs in Jiminy's controller at env.sim.timestep (the schema's 0.5 ms: 2 kHz, as on
# env/sim=paper), which is also its explicit-Euler step. What it maps, what it refuses and the
# differences between the two models: srbm/env/jiminy_sim.py. Schema: srbm/env/schema.py
# (JiminyConfig).
backend: jiminy
jiminy:
  # our joint (conf/robot/cassie.yaml model's names) -> the URDF's; ours = sign * Jiminy's + offset.
  # Every sign is +1 and every offset 0: cassie.xml's ref='-45' (knee) and ref='58' (tarsus)
  # cancel its bodies' rotated axes, so that both models read 0 in the same pose (checked by
  # tests/test_jiminy.py). The achilles rod, heel spring, foot crank and plantar rod have no
  # URDF joint: the rod is the distance constraint below, the heel spring is rigid.
  joints:
    left-hip-roll: {joint: hip_abduction_left}
    left-hip-yaw: {joint: hip_rotation_left}
    left-hip-pitch: {joint: hip_flexion_left}
    left-knee: {joint: knee_joint_left}
    left-shin: {joint: knee_to_shin_left}
    left-tarsus: {joint: ankle_joint_left}
    left-foot: {joint: toe_joint_left}
    right-hip-roll: {joint: hip_abduction_right}
    right-hip-yaw: {joint: hip_rotation_right}
    right-hip-pitch: {joint: hip_flexion_right}
    right-knee: {joint: knee_joint_right}
    right-shin: {joint: knee_to_shin_right}
    right-tarsus: {joint: ankle_joint_right}
    right-foot: {joint: toe_joint_right}
  foot_frames: [left_toe, right_toe]
  # the knee spring (the shin joint): cassie.xml's stiffness and damping. The URDF has the joint
  # but no spring; gym_jiminy locks it (drop these two entries for that: the shin then reads 0)
  springs:
    knee_to_shin_left: {stiffness: 1500.0, damping: 0.1}
    knee_to_shin_right: {stiffness: 1500.0, damping: 0.1}
  # the achilles rod between cassie.xml's two anchor points and of its length (the URDF has no
  # rod; gym_jiminy's points are the schema's, its length the start pose's distance)
  rod:
    length: 0.5012
    tarsus_point: [-0.11808, 0.02617, 0.00437]
