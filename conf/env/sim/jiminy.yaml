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
  # gym_jiminy_zoo's Cassie, built as gym_jiminy/envs/cassie.py builds it: its URDF with a
  # free-flyer, its hardware file (motors; the toes' mesh bounding boxes as contact points, of
  # which it keeps corners 2, 3, 6, 7: 4 per foot), its options file (explicit Euler, hard
  # constraint contacts, friction 0.5)
  package: gym_jiminy.envs
  urdf: data/bipedal_robots/cassie/cassie.urdf
  hardware: data/bipedal_robots/cassie/cassie_hardware.toml
  options: data/bipedal_robots/cassie/cassie_options.toml
  contact_corners: [2, 3, 6, 7]
  base_frame: pelvis
  foot_frames: [left_toe, right_toe]
  # our joint (conf/robot/cassie.yaml model's names) -> the URDF's; ours = sign * Jiminy's + offset.
  # Every sign is +1 and every offset 0: cassie.xml's ref='-45' (knee) and ref='58' (tarsus)
  # cancel its bodies' rotated axes, so that both models read 0 in the same pose (checked by
  # tests/test_jiminy.py). The achilles rod, heel spring, foot crank and plantar rod have no
  # URDF joint: the rod is a distance constraint (rods), the heel spring is rigid.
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
  # the knee spring (the shin joint) with cassie.xml's stiffness and damping: the URDF has the
  # joint but no spring. gym_jiminy locks it instead (env.jiminy.springs={} and
  # 'env.jiminy.locked=[knee_to_shin_left,knee_to_shin_right]': the shin then reads 0)
  springs:
    knee_to_shin_left: {stiffness: 1500.0, damping: 0.1}
    knee_to_shin_right: {stiffness: 1500.0, damping: 0.1}
  # the achilles rods between cassie.xml's anchor points (tarsus side: the undeflected heel
  # spring's end), of its length. gym_jiminy's: tarsus points (-0.12, 0.03, +-0.005), the length
  # the start pose's distance (length: null)
  rods:
    left: {frame_a: left_tarsus, point_a: [-0.11808, 0.02617, 0.00437],
           frame_b: hip_flexion_left, point_b: [0.0, 0.0, 0.045], length: 0.5012}
    right: {frame_a: right_tarsus, point_a: [-0.11808, 0.02617, -0.00437],
            frame_b: hip_flexion_right, point_b: [0.0, 0.0, -0.045], length: 0.5012}
