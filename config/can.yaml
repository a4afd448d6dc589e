# Drive bus: CANopen CiA 402 over SocketCAN, six drives in cyclic synchronous position mode (CSP).
# Every key is required (fd_data_bitrate only with fd: true); an unknown key, a wrong type or an
# out-of-range value is an error naming file:line:col. `kr210ctl busload` checks that the cycle
# below fits the bus.
interface: vcan0
rate_hz: 250                 # SYNC + PDO cycle [Hz]; 250 Hz = 4 ms, as KUKA RSI
bitrate: 1000000             # nominal bit rate [bit/s]
fd: false                    # true: CAN FD frames with bit-rate switch
fd_data_bitrate: 5000000     # data phase bit rate with fd [bit/s]
heartbeat_producer_ms: 100   # written to each drive's 0x1017
heartbeat_consumer_ms: 300   # master: a drive silent this long is lost
tpdo_timeout_cycles: 3       # master: no TPDO for this many cycles is a fault
sdo_timeout_ms: 20           # one SDO request to its response (ros2_canopen default)
transition_timeout_ms: 5000  # longest stay in one CiA 402 state while commanded (ros2_canopen: 5 s)
sdo_attempts: 3              # tries per SDO request (lost, corrupted or refused answers are retried)
# Fail safe: the master's own heartbeat and each drive's watchdog of it (written at bring-up).
master_node_id: 127          # the master's heartbeat is 0x700 + this id (state 0x05), from the cycle
master_heartbeat_ms: 100     # its period [ms]
drive_heartbeat_consumer_ms: 300  # each drive's 0x1016: the master silent this long stops the drive
abort_connection_option: 3   # 0x6007 on that loss: 0 none, 1 fault, 2 disable voltage, 3 quick stop
quick_stop_option: 2         # 0x605A: 2 = quick-stop ramp, then Switch on disabled
fault_reset_at_startup: false  # a drive found in fault at activation fails it (true: reset, logged)
# Drive-side safety layer (written at bring-up, each read back):
following_error_window_counts: 2000000  # 0x6065 [counts] (about 2.7 deg at joint 1); omit: not written
following_error_timeout_ms: 100         # 0x6066 [ms]
software_position_limits: true          # 0x607D from the joint limits of kr210.yaml ...
software_limit_margin_rad: 0.02         # ... widened by this, so the controller's own check comes first
sto_input_mask: 0x00000008   # 0x60FD bits that read 1 while Safe Torque Off is active (vendor specific; 0: not shown)
hold_with_brake: false       # true: brakes on, then drives off (Switched on) after hold_after_s standing still;
hold_after_s: 2.0            # the next motion enables and releases first [s, 0.1..3600; needs a `brake:`]
# sdo: set-up writes for every drive after the PDO mapping, each read back (vendor objects):
#   - {index: 0x2000, sub: 0, type: u16, value: 500}     # types u8 u16 u32 i8 i16 i32
# Per node (in its entry under `nodes:`), all optional:
#   identity: {vendor_id: 0x..., product_code: 0x..., revision_min: 0x..., revision_max: 0x...}
#             checked (0x1018) before anything is written; a different drive is refused
#   homing: none (default: absolute encoder, position checked against the joint limits at start-up)
#   homing: {method: 37, offset_counts: 0, timeout_ms: 30000, on_start_up: false}
#           (methods that move also need speed_switch, speed_zero [counts/s], acceleration)
#   brake: {mode: none|drive|master, release_ms: 100, engage_ms: 100}
#          (drive: the drive works its brake; the master waits release_ms after enabling before
#           any setpoint moves. master: the master works 0x60FE sub 1 bit 0 (1 = engage), which
#           must be mapped in an RPDO, e.g. rpdo number 2 with {index: 0x60FE, sub: 1, bits: 32};
#           released after the enable (release_ms before motion), engaged engage_ms before any
#           disable. Wire the output to drop with the power stage: a dead master sends nothing)
#   sdo: [...] as above, after the common list

pdo:                         # the same mapping on every drive; transmission type 1 = every SYNC
  rpdo:                      # master -> drive, COB-ID 0x200 + node
    - number: 1
      transmission_type: 1
      entries:
        - {index: 0x6040, sub: 0, bits: 16}   # controlword
        - {index: 0x607A, sub: 0, bits: 32}   # target position [counts]
  tpdo:                      # drive -> master, COB-ID 0x180 / 0x280 + node
    - number: 1
      transmission_type: 1
      entries:
        - {index: 0x6041, sub: 0, bits: 16}   # statusword
        - {index: 0x6064, sub: 0, bits: 32}   # position actual [counts]
    - number: 2
      transmission_type: 1
      entries:
        - {index: 0x606C, sub: 0, bits: 32}   # velocity actual [counts/s]

# Joint angle [rad] = direction * 2 pi * (counts - zero_offset_counts)
#                     / (counts_per_motor_turn * gear_ratio)
# 20-bit encoders; +-350 deg at gear 101 is 1.03e8 counts, well inside int32.
nodes:
  - {joint: 1, node_id: 1, counts_per_motor_turn: 1048576, gear_ratio: 160.0, direction: 1, zero_offset_counts: 0}
  - {joint: 2, node_id: 2, counts_per_motor_turn: 1048576, gear_ratio: 160.0, direction: 1, zero_offset_counts: 0}
  - {joint: 3, node_id: 3, counts_per_motor_turn: 1048576, gear_ratio: 147.0, direction: 1, zero_offset_counts: 0}
  - {joint: 4, node_id: 4, counts_per_motor_turn: 1048576, gear_ratio: 101.0, direction: -1, zero_offset_counts: 0}
  - {joint: 5, node_id: 5, counts_per_motor_turn: 1048576, gear_ratio: 101.0, direction: 1, zero_offset_counts: 0}
  - {joint: 6, node_id: 6, counts_per_motor_turn: 1048576, gear_ratio: 72.0, direction: -1, zero_offset_counts: 0}
