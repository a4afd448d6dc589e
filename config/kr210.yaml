# KUKA KR210 robot description for kr210ctl: kinematics, limits, IK settings, and the physical
# facts the simulator needs. Loaded by kr210::config::load_robot (config/src/robot.cpp), which
# rejects unknown keys, missing keys, wrong types, non-finite numbers and out-of-range values,
# naming file, key, line and column.
#
# Units are in the key names: _m metres, _deg degrees, _rad radians, _deg_s degrees per second,
# _rad_s2 / _rad_s3 radians per second squared / cubed, _kg, _kg_m2, _n, _n_m, _m_s.
# Joint order everywhere: joint_1 .. joint_6.
#
# Sources (the facts and their files: docs/kr210-model.md):
#   [urdf]  Udacity RoboND kuka_arm/urdf/kr210.urdf.xacro (geometry, limits, masses, inertias).
#   [moveit] kr210_claw_moveit/config/joint_limits.yaml (same velocities in rad/s; no accelerations).
#   [dh]    the modified (Craig) DH table derived from [urdf]: d1 = 0.33 + 0.42, d4 = 0.96 + 0.54,
#           d_gripper = 0.193 + 0.11; its forward product reproduces gripper_link at q = 0,
#           (2.153, 0, 1.946) m.

kinematics:
  # Modified DH rows i-1 -> i: T = Rx(alpha) * Tx(a) * Rz(theta) * Tz(d), theta = q_i + offset. [dh]
  dh:
    - {alpha_deg: 0, a_m: 0, d_m: 0.75, theta_offset_deg: 0}        # 0-1
    - {alpha_deg: -90, a_m: 0.35, d_m: 0, theta_offset_deg: -90}    # 1-2 (theta2 = q2 - 90 deg)
    - {alpha_deg: 0, a_m: 1.25, d_m: 0, theta_offset_deg: 0}        # 2-3
    - {alpha_deg: -90, a_m: -0.054, d_m: 1.5, theta_offset_deg: 0}  # 3-4
    - {alpha_deg: 90, a_m: 0, d_m: 0, theta_offset_deg: 0}          # 4-5
    - {alpha_deg: -90, a_m: 0, d_m: 0, theta_offset_deg: 0}         # 5-6
  # Fixed row 6 -> gripper_link (q = 0). [dh]
  tool: {alpha_deg: 0, a_m: 0, d_m: 0.303, theta_offset_deg: 0}
  # R_urdf(gripper_link) = R_dh(gripper) * R, R = Rz(yaw) * Ry(pitch) * Rx(roll): yaw 180 deg,
  # then pitch -90 deg (the Udacity DH-to-URDF correction).
  dh_to_urdf_rpy_deg: {roll: 0, pitch: -90, yaw: 180}

limits:
  # Position limits [urdf]; joint_3 is written there as -210 .. (155 - 90).
  lower_deg: [-185, -45, -210, -350, -125, -350]
  upper_deg: [185, 85, 65, 350, 125, 350]
  # Velocity limits [urdf], the KUKA KR 210 R2700 axis speeds (= [moveit] in rad/s).
  velocity_deg_s: [123, 115, 112, 179, 172, 219]
  # Acceleration and jerk: the robot description has none ([moveit] has_acceleration_limits:
  # false), so these are our choice. Each axis reaches top speed in 0.26-0.36 s with 0.2 s jerk
  # ramps: gentle for a 210 kg-class arm, whose real drives do better.
  # Cycle check at 100 % speed (budget 8 s). A jerk-limited move of D that cruises takes about
  # D/v + v/a + a/j. Worst PTP moves: joint_1 by 99.2 deg (drop <-> home) 1.73/2.15 + 2.15/6 +
  # 6/30 = 1.4 s; a 180 deg wrist flip of joint_4 3.14/3.12 + 3.12/12 + 12/60 = 1.5 s. The cycle
  # home -> pre-grasp (PTP 1.5) -> reach (LIN 0.2 m, 0.5) -> close (0.03 m at 0.05 m/s, 0.6) ->
  # lift (0.5) -> drop (PTP 1.5) -> open (0.6) -> home (PTP 1.5) is at most 6.7 s.
  acceleration_rad_s2: [6, 6, 6, 12, 12, 15]
  jerk_rad_s3: [30, 30, 30, 60, 60, 75]

ik:
  # Weights of the squared joint distance used to pick the IK solution nearest the current joints.
  # Equal weights: the nearest solution in plain joint space.
  selection_weights: [1, 1, 1, 1, 1, 1]
  # |q5| below this is the wrist singularity: q4 keeps the current value, q6 takes the rotation.
  # Snapping q5 to 0 there moves the gripper by at most this angle (0.06 deg) and 0.3 mm.
  wrist_singularity_rad: 0.001
  # Wrist centre closer than this to the joint_1 axis is the shoulder singularity: q1 keeps the
  # current value.
  shoulder_singularity_m: 0.001
  # Elbow within this angle of stretched or folded (the workspace boundary): flagged singular.
  elbow_singularity_rad: 0.001

# Rigid links [urdf] <inertial>: mass, centre of mass in the link frame, diagonal inertia (products
# are 0). Order: base_link, link_1 .. link_6, gripper_link. These are the Udacity values, far below
# the CAD masses of the real arm (kuka_experimental kr210l150: link_3 710 kg).
links:
  - {name: base_link, mass_kg: 150, com_m: [0, 0, 0], inertia_diag_kg_m2: [60, 70, 100]}
  - {name: link_1, mass_kg: 138, com_m: [0, 0, 0.4], inertia_diag_kg_m2: [30, 50, 50]}
  - {name: link_2, mass_kg: 95, com_m: [0, 0, 0.44751], inertia_diag_kg_m2: [40, 40, 10]}
  - {name: link_3, mass_kg: 71, com_m: [0.18842, 0.18344, -0.042799], inertia_diag_kg_m2: [1, 10, 10]}
  - {name: link_4, mass_kg: 17, com_m: [0.27146, -0.007326, 0], inertia_diag_kg_m2: [0.18, 0.55, 0.64]}
  - {name: link_5, mass_kg: 7, com_m: [0, 0, 0], inertia_diag_kg_m2: [0.04, 0.068, 0.068]}
  - {name: link_6, mass_kg: 0.5, com_m: [0, 0, 0], inertia_diag_kg_m2: [0.004, 0.003, 0.003]}
  - {name: gripper_link, mass_kg: 0.3, com_m: [0, 0, 0], inertia_diag_kg_m2: [0.0001, 0.0002, 0.0001]}

# URDF joints [urdf]: origin of the child frame in the parent frame (rpy 0 for every joint),
# axis in the child frame, effort limit. Order: joint_1 .. joint_6, gripper_joint (fixed,
# link_6 -> gripper_link: 0.11 m, the xacro comment's 0.087 is stale; it has no effort and the
# URDF default axis). The loader checks this chain against the DH table.
urdf_joints:
  - {name: joint_1, origin_m: [0, 0, 0.33], axis: [0, 0, 1], effort_limit_n_m: 300}
  - {name: joint_2, origin_m: [0.35, 0, 0.42], axis: [0, 1, 0], effort_limit_n_m: 300}
  - {name: joint_3, origin_m: [0, 0, 1.25], axis: [0, 1, 0], effort_limit_n_m: 300}
  - {name: joint_4, origin_m: [0.96, 0, -0.054], axis: [1, 0, 0], effort_limit_n_m: 300}
  - {name: joint_5, origin_m: [0.54, 0, 0], axis: [0, 1, 0], effort_limit_n_m: 300}
  - {name: joint_6, origin_m: [0.193, 0, 0], axis: [1, 0, 0], effort_limit_n_m: 300}
  - {name: gripper_joint, origin_m: [0.11, 0, 0], axis: [1, 0, 0], effort_limit_n_m: 0}

# Two-finger gripper [urdf] and kr210.md "Gripper geometry" (mesh bounding boxes).
gripper:
  # Prismatic finger joints (right +y, left -y; positive q closes both).
  finger_lower_m: -0.01
  finger_upper_m: 0.06
  finger_velocity_m_s: 0.05
  finger_effort_n: 100
  finger_damping: 0.7  # [N s/m]
  finger_mass_kg: 0.1
  # Inner-face gap = gap_at_zero_m - 2 q: open (-0.01) 0.14 m, close (0.02) 0.08 m, which squeezes
  # the 0.10 m target cylinder by 1 cm a side (trajectory_sampler.cpp OperateGripper).
  gap_at_zero_m: 0.12
  open_command_m: -0.01
  close_command_m: 0.02
  friction_mu: 30  # finger contact mu (kr210.gazebo.xacro)
  # Boxes (x, y, z): gripper_base centred on gripper_link, each finger centred on its joint origin.
  base_box_m: [0.15, 0.20, 0.10]
  finger_box_m: [0.15, 0.025, 0.05]
  right_finger_origin_m: [0.15, -0.0725, 0]
  left_finger_origin_m: [0.15, 0.0725, 0]

# Collision model (used by the planner's checker, collision/, and by the simulator). Shapes from
# docs/collision-model.md (figures, source and method): the axis-aligned bounding boxes (in each URDF
# link frame) of the collision meshes of kuka_experimental's kr210l150 (as shipped with the
# Udacity kuka_arm package), and for link_6, a disc, the cylinder along x that fits it exactly.
# Boxes, not capsules: for every link the box is the smaller volume or the capsules pass below
# the floor and into their neighbours (collision.md: the all-capsule model overlaps at q = 0 for
# checked pairs, the all-box model does not). The gripper base and the fingers are the boxes of
# the `gripper` section above (the same mesh boxes); the held object is the target cylinder of
# scene.yaml. shape: box {center_m, size_m (full sides)} | capsule or cylinder {p0_m, p1_m
# (cap centres / end-face centres), radius_m}.
collision:
  links:
    - {name: base_link, shape: box, center_m: [-0.095, 0.0, 0.165], size_m: [1.189, 0.999, 0.331]}
    - {name: link_1, shape: box, center_m: [0.027, -0.001, 0.332], size_m: [1.140, 0.919, 0.664]}
    - {name: link_2, shape: box, center_m: [-0.009, -0.162, 0.608], size_m: [0.477, 0.492, 1.664]}
    - {name: link_3, shape: box, center_m: [0.276, 0.054, -0.056], size_m: [1.363, 0.477, 0.534]}
    - {name: link_4, shape: box, center_m: [0.323, -0.005, 0.0], size_m: [0.647, 0.337, 0.242]}
    - {name: link_5, shape: box, center_m: [0.036, 0.0, 0.0], size_m: [0.313, 0.240, 0.240]}
    - {name: link_6, shape: cylinder, p0_m: [0.0, 0.0, 0.0], p1_m: [0.037, 0.0, 0.0], radius_m: 0.099}
  # Self-collision pairs that are checked: those whose meshes can touch within the joint limits
  # (collision.md section 3: exact GJK on the convex hulls over 20 000 samples). Adjacent links
  # always overlap at their joints and are never checked; the pairs whose meshes never touch
  # (e.g. link_3 against anything, link_2 against link_4..link_6) are left out too. Parts:
  # base_link, link_1 .. link_6, gripper, finger_right, finger_left.
  self_pairs:
    - [base_link, link_4]
    - [base_link, link_5]
    - [base_link, link_6]
    - [base_link, gripper]
    - [base_link, finger_right]
    - [base_link, finger_left]
    - [link_1, link_4]
    - [link_1, link_5]
    - [link_1, link_6]
    - [link_1, gripper]
    - [link_1, finger_right]
    - [link_1, finger_left]
    - [link_2, gripper]
    - [link_2, finger_right]
    - [link_2, finger_left]
    - [link_4, link_6]          # only at |q5| >= 124.5 deg on the meshes
    - [finger_right, finger_left]  # only fully closed (q = 0.06 m)
