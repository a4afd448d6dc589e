# The simulated world and the pick-and-place task, in base_link coordinates [m, rad, kg].
# Facts from docs/kr210-model.md ("World objects"); the task poses are chosen for the
# gripper geometry of config/kr210.yaml so that the cylinder sits between the fingers.

shelf:
  front_x: 2.49            # face towards the robot
  back_x: 2.91
  bottom_z: 0.189
  top_z: 3.189
  board_thickness: 0.10
  board_tops: [0.789, 1.556, 2.3225, 3.189]   # the last one is the roof
  uprights_y:              # [y_min, y_max] of each upright; the bays lie between them
    - [-1.4, -1.3]
    - [-0.5, -0.4]
    - [0.4, 0.5]
    - [1.3, 1.4]
  friction: 0.6

bin:
  center_xy: [0.0, 2.5]
  bottom_z: 0.19
  inner_radius: 0.435
  outer_radius: 0.5
  height: 1.0
  floor_thickness: 0.046
  wall_segments: 12
  friction: 0.6

target:
  radius: 0.05
  length: 0.25
  mass: 0.05
  friction: 1.0
  spawn_locations:          # 1-based in the CLI (--target N); centre of the cylinder
    - [2.6, 0.9, 0.911]
    - [2.6, 0.0, 0.911]
    - [2.6, -0.9, 0.911]
    - [2.6, 0.9, 1.681]
    - [2.6, 0.0, 1.681]
    - [2.6, -0.9, 1.681]
    - [2.6, 0.9, 2.445]
    - [2.6, 0.0, 2.445]
    - [2.6, -0.9, 2.445]

task:
  home_joints: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  # gripper_link at the grasp, relative to the cylinder centre: the finger centres (0.15 ahead of
  # gripper_link) on the cylinder axis, at the cylinder's mid height. Gripper x along base +x.
  grasp_offset: [-0.15, 0.0, 0.0]
  pregrasp_backoff: 0.5     # pre-grasp = grasp - backoff along x, clear of the shelf front; the approach is a straight line
  lift: 0.03                # straight up after the grasp
  withdraw: 0.5             # then straight back out of the shelf
  drop_position: [-0.1, 2.5, 1.65]   # gripper_link above the bin (identity orientation)
  bin_via_offset: [0.0, -0.6, 0.1]   # via point of to_bin (from the drop position), taken only
                                     # when the direct joint move to the drop is not clear of the
                                     # shelf: swing round pulled in, then reach over the bin
  via_blend: 0.8            # [s] pass the via point without stopping: the move to the drop takes
                            # over this long before the move to the via would end (0: stop there)
  release_retreat: 0.15     # straight up after the release
  clearance: 0.01           # minimum gap of gripper, fingers and held cylinder to the shelf
  check_step: 0.01          # [s] sampling of the planned path for the clearance check
  grasp_timeout: 3.0        # [s] close (or open) must finish within this
  settle_time: 1.0          # [s] wait before judging "at rest in the bin"

simulation:
  step: 0.001               # [s] fixed physics step
  solver_iterations: 20     # dWorldQuickStep iterations
  position_gain: 60.0       # [1/s] drive position loop (velocity set-point = ff + gain * error)
  effort_scale: 10.0
  realtime_max_steps: 20    # at most this many physics steps per write in realtime mode
  contact_erp: 0.1
  contact_cfm: 1.0e-3
  max_correcting_velocity: 0.2   # [m/s]
  rolling_friction: 0.002        # [m] rolling resistance of the cylinder on shelf, bin, ground
  gripper_stop_velocity: 0.002   # [m/s] a finger slower than this counts as stopped
  gripper_stop_time: 0.05        # [s] stopped this long = the open/close has finished
  gripper_loss_gap: 0.004        # [m] holding, the gap closing this much more = object lost

# Extra static obstacles beside the shelf and the bin (none here; see
# config/scene_obstacles.yaml). Each: {name, shape: box, center, size (full sides)} or
# {name, shape: cylinder, center, radius, length (axis vertical)}, optional rpy [rad]
# (R = Rz(yaw) Ry(pitch) Rx(roll)). The collision name is "obstacle.<name>".
obstacles: []
