#pragma once
/// The drive bus configuration (config/can.yaml): interface, cycle rate, bit rates, the six
/// CiA 402 drives (node id and unit scaling per joint), heartbeat and timeout settings, and the
/// PDO mappings every drive uses. Loading is set-up code: it allocates and throws ConfigError
/// (file:line:col, the value found and what is allowed).

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace kr210::config {

inline constexpr int kCanJoints = 6;

/// One mapped object: (index, sub, length in bits: 8, 16 or 32).
struct CanPdoEntry {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint8_t bits = 0;
};

/// One PDO of every drive: number 1..4 (COB-ID 0x180/0x200 + 0x100 * (n - 1) + node id),
/// transmission type (1..240 = every n-th SYNC, 254/255 = event driven) and its mapping.
struct CanPdoConfig {
  int number = 1;
  int transmission_type = 1;
  std::vector<CanPdoEntry> entries;
  /// Payload bytes (sum of entry bits, rounded up).
  [[nodiscard]] std::size_t byte_length() const noexcept;
};

/// The type of one set-up SDO write (CiA 301 basic types): its size on the bus and value range.
enum class CanSdoType : std::uint8_t { u8, u16, u32, i8, i16, i32 };
/// Bytes of `t` on the bus (1, 2 or 4).
[[nodiscard]] std::uint8_t sdo_size(CanSdoType t) noexcept;
[[nodiscard]] const char* to_string(CanSdoType t) noexcept;

/// One SDO write of a set-up list (can.yaml `sdo:`, for all nodes or per node): written at
/// bring-up after the PDO mapping, then read back and compared (vendor objects live here).
struct CanSdoWrite {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  CanSdoType type = CanSdoType::u32;
  std::int64_t value = 0;  ///< within the type's range
  int line = 0;            ///< where it was given in the file (for messages)
  /// The value as the drive holds it (two's complement, `size` bytes).
  [[nodiscard]] std::uint32_t raw() const noexcept;
};

/// The drive expected at a node id (0x1018): checked before anything is written to it. Each
/// field unset means "any".
struct CanIdentity {
  std::optional<std::uint32_t> vendor_id;     ///< 0x1018 sub 1
  std::optional<std::uint32_t> product_code;  ///< 0x1018 sub 2
  std::optional<std::uint32_t> revision_min;  ///< 0x1018 sub 3, inclusive
  std::optional<std::uint32_t> revision_max;  ///< 0x1018 sub 3, inclusive
  [[nodiscard]] bool any() const noexcept {
    return vendor_id || product_code || revision_min || revision_max;
  }
};

/// How a joint finds its zero.
enum class CanHomingKind : std::uint8_t {
  none,    ///< absolute encoder: never homed; the position is checked at start-up
  cia402,  ///< CiA 402 homing mode (0x6060 = 6) with the method below
};
struct CanHoming {
  CanHomingKind kind = CanHomingKind::none;
  int method = 37;                 ///< 0x6098 (INTEGER8); 35/37 = current position is home
  std::uint32_t speed_switch = 0;  ///< 0x6099 sub 1 [counts/s], search for the switch
  std::uint32_t speed_zero = 0;    ///< 0x6099 sub 2 [counts/s], search for zero
  std::uint32_t acceleration = 0;  ///< 0x609A [counts/s^2]
  std::int32_t offset_counts = 0;  ///< 0x607C home offset
  int timeout_ms = 30000;          ///< homing not attained by then is a failure
  bool on_start_up = false;        ///< also home at every activation (run, pick-place)
};

/// Who works a joint's holding brake.
enum class CanBrakeMode : std::uint8_t {
  none,    ///< no brake
  drive,   ///< the drive closes it when leaving Operation enabled, opens it on enable
  master,  ///< the master sets 0x60FE sub 1 bit 0 (1 = engage), mapped in an RPDO
};
struct CanBrake {
  CanBrakeMode mode = CanBrakeMode::none;
  int release_ms = 0;  ///< from enable (or the output cleared) to the brake open
  int engage_ms = 0;   ///< from the output set (or disable) to the brake closed
};

/// One drive. Joint angle [rad] = direction * 2 pi * (counts - zero_offset_counts) /
/// (counts_per_motor_turn * gear_ratio).
struct CanNodeConfig {
  int joint = 1;  ///< 1..6 (A1..A6)
  int node_id = 1;
  double counts_per_motor_turn = 1 << 20;  ///< encoder counts per motor revolution
  double gear_ratio = 100.0;               ///< motor turns per joint turn, > 0
  int direction = 1;                       ///< +1 or -1
  std::int64_t zero_offset_counts = 0;     ///< counts at joint angle 0 (int32 range)
  CanIdentity identity;                    ///< expected drive (optional `identity:`)
  CanHoming homing;                        ///< `homing:` none (default) or a CiA 402 method
  CanBrake brake;                          ///< `brake:` (default none)
  std::vector<CanSdoWrite> sdo;            ///< this node's set-up list, after the common one
};

struct CanConfig {
  std::string interface = "vcan0";
  double rate_hz = 250.0;                    ///< SYNC / PDO cycle rate
  std::int64_t bitrate = 1'000'000;          ///< nominal (arbitration) bit rate [bit/s]
  bool fd = false;                           ///< CAN FD frames with bit-rate switch
  std::int64_t fd_data_bitrate = 5'000'000;  ///< data-phase bit rate with fd [bit/s]
  int heartbeat_producer_ms = 100;           ///< each drive's 0x1017 (0 = off)
  int heartbeat_consumer_ms = 300;           ///< master declares a node lost after this silence
  int tpdo_timeout_cycles = 3;               ///< feedback missing this many cycles is a fault
  int sdo_timeout_ms = 20;                   ///< one SDO request to its response
  int transition_timeout_ms = 5000;          ///< longest stay in one CiA 402 state while commanded
  /// SDO tries per request (each waits sdo_timeout_ms); a corrupted, lost or refused answer is
  /// retried, a write whose read-back differs is written again.
  int sdo_attempts = 3;
  /// The master's own node id: its heartbeat is 0x700 + this id, the drives' consumer watches it.
  int master_node_id = 127;
  /// The master's heartbeat period [ms], sent from the control loop's cycle (0 = none).
  int master_heartbeat_ms = 100;
  /// Written to each drive's heartbeat consumer 0x1016 sub 1: a drive that misses the master's
  /// heartbeat this long raises EMCY 0x8130 and reacts per abort_connection_option (0 = off).
  int drive_heartbeat_consumer_ms = 300;
  /// 0x6007 abort connection option: 0 none, 1 fault, 2 disable voltage, 3 quick stop.
  int abort_connection_option = 3;
  /// 0x605A quick stop option: 0 disable, 1/2 slow-down/quick-stop ramp then disable, 5/6 the
  /// same and stay in Quick stop active.
  int quick_stop_option = 2;
  /// A drive found in fault at activation is reset (logged) only when this is true; otherwise the
  /// activation fails naming its error code.
  bool fault_reset_at_startup = false;
  /// 0x6065 following error window [counts] written to every drive (nullopt: not written).
  std::optional<std::uint32_t> following_error_window_counts;
  /// 0x6066 following error time out [ms] (written with the window).
  int following_error_timeout_ms = 100;
  /// 0x607D software position limits written from the robot's joint limits (plus
  /// software_limit_margin_rad beyond them, so the controller's own limit check comes first).
  bool software_position_limits = true;
  double software_limit_margin_rad = 0.02;
  /// 0x60FD (digital inputs) bits that read 1 while Safe Torque Off is active (0: the drive does
  /// not show STO there; a drive that stays in Switched on is then reported as "STO may be
  /// active").
  std::uint32_t sto_input_mask = 0;
  /// Engage the brakes and disable the drives after standing still hold_after_s; enable and
  /// release before the next motion.
  bool hold_with_brake = false;
  double hold_after_s = 2.0;
  std::vector<CanSdoWrite> sdo;    ///< set-up list written to every drive (before its own)
  std::vector<CanPdoConfig> rpdo;  ///< master -> drive (same mapping on every drive)
  std::vector<CanPdoConfig> tpdo;  ///< drive -> master
  std::array<CanNodeConfig, kCanJoints> nodes{};  ///< indexed by joint - 1
};

/// The CiA 402 interpolation period (0x60C2) the master writes to every drive: the cycle as
/// value * 10^exponent s.
struct InterpolationPeriod {
  std::uint8_t value = 0;    ///< 0x60C2 sub 1, 1..255
  std::int8_t exponent = 0;  ///< 0x60C2 sub 2, -3 (ms) .. -6 (us)
};
/// The 0x60C2 encoding of the period 1 / rate_hz (to 1e-6 of it), or nullopt when no value
/// 1..255 with an exponent -3..-6 gives it: then the drives cannot be told the cycle (333 Hz,
/// 3.003 ms, is such a rate; below 3.92 Hz the period is over 255 ms). Every period it accepts is
/// also a whole number of microseconds (the SYNC period 0x1006). noexcept, no allocation.
[[nodiscard]] std::optional<InterpolationPeriod> interpolation_period(double rate_hz) noexcept;

/// Loads and validates a can.yaml. Every key is required except fd_data_bitrate (needed with
/// fd: true); an unknown key is an error naming the nearest allowed one.
CanConfig load_can_config(const std::string& path);
/// The same from text; `name` stands for the file in messages.
CanConfig parse_can_config(const std::string& text, const std::string& name);

/// config/can.yaml in the source tree.
std::string default_can_config_path();

}  // namespace kr210::config
