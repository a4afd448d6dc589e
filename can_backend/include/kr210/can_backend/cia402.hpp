#pragma once
/// kr210::can_backend::cia402: the CiA 402 power state machine, drive side and master side.
///
/// Pure functions over statusword (0x6041) and controlword (0x6040) values, and a master-side
/// per-drive state machine object that is told the statusword each cycle and answers with the
/// controlword to send. Time is passed in. Everything is noexcept and allocation free; one
/// DriveStateMachine belongs to one thread (the control thread).

#include <chrono>
#include <cstdint>

namespace kr210::can_backend::cia402 {

using Duration = std::chrono::nanoseconds;

// Object indices.
inline constexpr std::uint16_t kObjControlword = 0x6040;
inline constexpr std::uint16_t kObjStatusword = 0x6041;
inline constexpr std::uint16_t kObjModesOfOperation = 0x6060;
inline constexpr std::uint16_t kObjModesDisplay = 0x6061;
inline constexpr std::uint16_t kObjPositionActual = 0x6064;
inline constexpr std::uint16_t kObjVelocityActual = 0x606C;
inline constexpr std::uint16_t kObjTargetPosition = 0x607A;
inline constexpr std::uint16_t kObjInterpolationPeriod = 0x60C2;
inline constexpr std::uint16_t kObjErrorCode = 0x603F;
inline constexpr std::uint16_t kObjSupportedModes = 0x6502;
inline constexpr std::uint16_t kObjAbortConnectionOption = 0x6007;  ///< INTEGER16, 0..3
inline constexpr std::uint16_t kObjQuickStopOption = 0x605A;        ///< INTEGER16, 0..8
inline constexpr std::uint16_t kEmcyHeartbeatLost = 0x8130;  ///< life guard / heartbeat error

/// Statusword bits.
namespace sw {
inline constexpr std::uint16_t kReadyToSwitchOn = 1u << 0;
inline constexpr std::uint16_t kSwitchedOn = 1u << 1;
inline constexpr std::uint16_t kOperationEnabled = 1u << 2;
inline constexpr std::uint16_t kFault = 1u << 3;
inline constexpr std::uint16_t kVoltageEnabled = 1u << 4;
inline constexpr std::uint16_t kQuickStop = 1u << 5;  ///< 0 = quick stop active
inline constexpr std::uint16_t kSwitchOnDisabled = 1u << 6;
inline constexpr std::uint16_t kWarning = 1u << 7;
inline constexpr std::uint16_t kRemote = 1u << 9;
inline constexpr std::uint16_t kTargetReached = 1u << 10;
inline constexpr std::uint16_t kInternalLimit = 1u << 11;
inline constexpr std::uint16_t kModeSpecific12 = 1u << 12;  ///< CSP: drive follows the target
inline constexpr std::uint16_t kModeSpecific13 = 1u << 13;  ///< CSP: following error
}  // namespace sw

/// Controlword bits and commands (command values use bits 0..3 and 7).
namespace cw {
inline constexpr std::uint16_t kSwitchOnBit = 1u << 0;
inline constexpr std::uint16_t kEnableVoltageBit = 1u << 1;
inline constexpr std::uint16_t kQuickStopBit = 1u << 2;  ///< 0 = quick stop
inline constexpr std::uint16_t kEnableOperationBit = 1u << 3;
inline constexpr std::uint16_t kFaultResetBit = 1u << 7;
inline constexpr std::uint16_t kHaltBit = 1u << 8;

inline constexpr std::uint16_t kShutdown = 0x0006;         ///< T2, T6, T8
inline constexpr std::uint16_t kSwitchOn = 0x0007;         ///< T3 (also disable operation, T5)
inline constexpr std::uint16_t kEnableOperation = 0x000F;  ///< T4, T16
inline constexpr std::uint16_t kDisableVoltage = 0x0000;   ///< T7, T9, T10, T12
inline constexpr std::uint16_t kQuickStop = 0x0002;        ///< T11 (T7, T10 from RtSO / SO)
inline constexpr std::uint16_t kFaultReset = 0x0080;       ///< T15 on the 0 -> 1 edge of bit 7
}  // namespace cw

enum class State : std::uint8_t {
  not_ready_to_switch_on,
  switch_on_disabled,
  ready_to_switch_on,
  switched_on,
  operation_enabled,
  quick_stop_active,
  fault_reaction_active,
  fault,
  unknown,  ///< a statusword matching no row of the table
};

[[nodiscard]] const char* to_string(State s) noexcept;

/// Decodes the power state from a statusword (CiA 402 table: masks 0x4F / 0x6F).
[[nodiscard]] State decode_statusword(std::uint16_t statusword) noexcept;

/// The canonical statusword bits (0..6) of a state, as a drive reports it (bit 4 voltage enabled
/// set from ready-to-switch-on on; other bits 0). decode_statusword(encode_state(s)) == s.
[[nodiscard]] std::uint16_t encode_state(State s) noexcept;

/// Drive side: the state after the drive receives `controlword` in `current` (the previous
/// controlword is needed for the fault-reset edge). Faults are raised by the drive, not here.
/// not_ready_to_switch_on and fault_reaction_active are left by the drive itself (T1, T14).
[[nodiscard]] State drive_transition(State current, std::uint16_t controlword,
                                     std::uint16_t previous_controlword) noexcept;

/// What the master wants of one drive.
enum class Target : std::uint8_t {
  disabled,     ///< disable voltage: to switch on disabled (power stage off)
  enabled,      ///< operation enabled (shutdown, switch on, enable operation)
  quick_stop,   ///< quick stop: reached in quick stop active or switch on disabled
  fault_reset,  ///< clear a fault with a 0 -> 1 edge of bit 7; reached in switch on disabled
  switched_on,  ///< shutdown, switch on (or disable operation): powered, not enabled
};

[[nodiscard]] const char* to_string(Target t) noexcept;

enum class Progress : std::uint8_t {
  in_progress,  ///< commanding the next transition
  reached,      ///< the drive is in the target state
  timed_out,    ///< no state change within the transition timeout: see stuck_state()
  fault,        ///< the drive is in fault (or fault reaction) and the target is not fault_reset
};

[[nodiscard]] const char* to_string(Progress p) noexcept;

/// Master-side CiA 402 state machine of one drive.
class DriveStateMachine {
 public:
  struct Step {
    std::uint16_t controlword = cw::kDisableVoltage;  ///< send this in this cycle's RPDO
    Progress progress = Progress::in_progress;
    State state = State::unknown;  ///< decoded from the statusword given
  };

  /// transition_timeout: the longest the drive may stay in one state while a transition is
  /// commanded (ros2_canopen uses 5 s).
  explicit DriveStateMachine(Duration transition_timeout) noexcept : timeout_(transition_timeout) {}

  /// Sets a new target; restarts the transition timer at `now`.
  void request(Target target, Duration now) noexcept;

  /// One cycle: the statusword just received and the current time; returns the controlword to
  /// send and the progress. Call once per cycle.
  [[nodiscard]] Step update(std::uint16_t statusword, Duration now) noexcept;

  [[nodiscard]] Target target() const noexcept { return target_; }
  [[nodiscard]] State state() const noexcept { return state_; }
  /// The state the drive stayed in when progress became timed_out.
  [[nodiscard]] State stuck_state() const noexcept { return stuck_; }
  [[nodiscard]] std::uint16_t last_controlword() const noexcept { return last_cw_; }

 private:
  Duration timeout_;
  Target target_ = Target::disabled;
  State state_ = State::unknown;
  State stuck_ = State::unknown;
  Duration since_{0};  // when the drive entered state_ (or the target was set)
  std::uint16_t last_cw_ = cw::kDisableVoltage;
  bool timed_out_ = false;
  bool reset_sent_ = false;  // this fault reset has raised bit 7 (edge made)
};

}  // namespace kr210::can_backend::cia402
