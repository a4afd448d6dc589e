# Named tool and base frames for kr210ctl (docs/programming.md): select them with --tool NAME and
# --base NAME (fk, ik, plan lin, plan circ). Loaded by kr210::config::load_frames
# (config/src/frames.cpp), strict like every config file.
#
# A tool is the TCP pose relative to the flange, link_6 of the URDF (x along the tool axis, the
# direction the gripper points). A base is a work object's pose relative to base_link.
# Units: xyz_m metres; rpy_deg roll, pitch, yaw in degrees, R = Rz(yaw) Ry(pitch) Rx(roll).
#
# Built in, always there and not redefinable here: tool `gripper` (gripper_link, 0.11 m along x
# of link_6: the robot file's gripper_joint) and base `robot` (base_link). They are the defaults,
# so a command without --tool and --base works as before.
frames:
  tools:
    # Between the fingertips: the finger boxes reach 0.15 + 0.075 m past gripper_link.
    - {name: fingertips, xyz_m: [0.335, 0, 0], rpy_deg: [0, 0, 0]}
  bases:
    # An example work object: a table corner 1.6 m in front of the robot, 0.4 m to its right and
    # 0.6 m up, its axes turned 90 deg about z.
    - {name: table, xyz_m: [1.6, -0.4, 0.6], rpy_deg: [0, 0, 90]}
