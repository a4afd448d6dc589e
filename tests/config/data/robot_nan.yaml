# A robot file with a non-finite DH length: load_robot must name kinematics.dh[2].a_m and line 6.
kinematics:
  dh:
    - {alpha_deg: 0, a_m: 0, d_m: 0.75, theta_offset_deg: 0}
    - {alpha_deg: -90, a_m: 0.35, d_m: 0, theta_offset_deg: -90}
    - {alpha_deg: 0, a_m: .nan, d_m: 0, theta_offset_deg: 0}
    - {alpha_deg: -90, a_m: -0.054, d_m: 1.5, theta_offset_deg: 0}
    - {alpha_deg: 90, a_m: 0, d_m: 0, theta_offset_deg: 0}
    - {alpha_deg: -90, a_m: 0, d_m: 0, theta_offset_deg: 0}
  tool: {alpha_deg: 0, a_m: 0, d_m: 0.303, theta_offset_deg: 0}
  dh_to_urdf_rpy_deg: {roll: 0, pitch: -90, yaw: 180}
limits: {}
ik: {}
links: []
urdf_joints: []
gripper: {}
