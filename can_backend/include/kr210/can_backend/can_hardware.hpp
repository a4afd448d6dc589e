#pragma once
/// kr210::can_backend::CanHardware: the `can` HAL backend, six CiA 402 drives in cyclic synchronous
/// position mode (CSP) on one SocketCAN bus, configured from config/can.yaml.
///
///   configure  bus-load check (refused above 100 %), socket open, NMT pre-operational, then per
///              drive SDO writes, each read back and checked: mode of operation 8 (CSP), the
///              interpolation period (0x60C2), RPDO/TPDO COB-IDs, transmission types and
///              mappings (unused PDOs disabled), heartbeat producer time (0x1017), the drive's
///              watchdog of the master: heartbeat consumer 0x1016 sub 1 (master_node_id,
///              drive_heartbeat_consumer_ms), abort connection option 0x6007 and quick stop
///              option 0x605A. Each SDO request is tried sdo_attempts times (lost, corrupted and
///              refused answers, and a read-back that differs, are retried). A drive that does
///              not answer, aborts every try, or reads back another value is named in the error.
///   activate   NMT start, then every drive through the CiA 402 state machine to Operation
///              enabled (one timeout per transition; the error names the drive and the state it
///              stayed in). A drive found in fault is reset only with fault_reset_at_startup
///              (the reset is then reported by start_up_notes()); otherwise the activation fails
///              naming its error code (EMCY seen, else 0x603F read by SDO). Every failure path
///              sends every drive "disable voltage" (0x0000) for a few cycles, then NMT
///              pre-operational. Targets sent meanwhile equal the measured positions, and
///              afterwards command() = state() = the measured position: nothing jumps.
///   read       takes the TPDOs received since the last cycle (statusword, position actual,
///              velocity actual, as mapped) and checks each drive: heartbeat within its consumer
///              time, no EMCY, no statusword fault bit, still Operation enabled, NMT
///              operational, no TPDO missing for tpdo_timeout_cycles SYNCs, no bus-off. The first
///              violation is latched: read returns error and error_message() names the node, the
///              joint and the reason. Malformed and unknown frames are counted and ignored.
///   write      sends each drive's RPDOs (controlword "enable operation", target position in
///              counts, target velocity if mapped), then SYNC, and every master_heartbeat_ms the
///              master's heartbeat (0x700 + master_node_id, state 0x05): it stops when the loop
///              stops, and the drives' own watchdog then stops them. On a latched fault the
///              reaction depends on the class (stop_reaction()): where the bus still carries
///              commands (one drive's EMCY, fault, disable or NMT change) the other drives keep
///              following the controller's jerk-limited stop and the faulted one gets quick stop;
///              where the master cannot rely on the bus any more (heartbeat or feedback lost, bus
///              off, send/receive failure, a command out of range) every drive gets quick stop
///              (controlword 0x0002: it brakes on its own ramp, 0x605A). write returns error.
///   brakes    per joint (can.yaml brake:): drive-managed ones the drive works itself (the master
///              waits release_ms after enabling before a setpoint moves); master-managed ones
///              through 0x60FE sub 1 bit 0 in an RPDO (1 = engage): engaged whenever the master
///              sends anything but "enable operation", a brake is not released or the drive is
///              not in Operation enabled; released after the enable, release_ms before the
///              first setpoint moves. Every way down engages them first: deactivate holds
///              position engage_ms with the drives enabled, then disables; the fault reactions,
///              emergency_stop() and the set-up failure paths send the output engaged; a master
///              that dies stops sending, and the drive drops its brake output with its power
///              stage (the emulator models that wiring, see drive_emulator.hpp).
///   hold       request_hold(true) (hold_with_brake, from the controller's standstill): brakes
///              engaged, engage_ms holding position with the drives enabled, then each drive to
///              Switched on (and drive-managed engage_ms); request_hold(false): to Operation
///              enabled, brakes released, release_ms holding the measured position; then
///              released and the commands are followed again. A drive that does not follow
///              within transition_timeout_ms, or leaves for any other state, is latched.
///   deactivate every drive that still answers to Switch on disabled, then NMT pre-operational.
///              A drive silent for heartbeat_consumer_ms is not waited for (its own watchdog has
///              stopped it; the latched fault names it).            shutdown: also closes.
///   emergency_stop  async-signal-safe: halts the cycle, then quick stop and disable voltage to
///              every drive on the open socket, for the crash handler
///              (kr210/control/fail_safe.hpp).
///
/// The drive bus has no gripper: by default a gripper command is reported done at once and
/// holding false; CanGripper::ideal reports an ideal gripper instead (for sequences that need
/// grasp feedback; it is a stand-in, not a measurement).
/// Loop time: read/write take the loop's clock; the drives run in real time, so the controller
/// must use its realtime clock with this backend (a stepped clock runs cycles faster than the
/// bus answers and trips the TPDO check).
///
/// Threads: lifecycle calls on one set-up thread (they block for up to the configured timeouts,
/// allocate, and return a message); read/write on the control thread only (noexcept, no
/// allocation, no blocking); never both at once. stats()/node_stats()/fault() on the control
/// thread, or on any thread while the loop is stopped.

#include "kr210/can_backend/canopen.hpp"
#include "kr210/can_backend/cia402.hpp"
#include "kr210/can_backend/sdo_client.hpp"
#include "kr210/can_backend/socketcan.hpp"
#include "kr210/can_backend/units.hpp"
#include "kr210/config/can.hpp"
#include "kr210/hal/hardware.hpp"

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <thread>
#include <vector>

namespace kr210::can_backend {

/// Why the backend latched a fault.
enum class CanFault : std::uint8_t {
  none,
  heartbeat_lost,     ///< no heartbeat within heartbeat_consumer_ms
  nmt_state,          ///< a drive reported boot-up, stopped or pre-operational while active
  emcy,               ///< a drive sent an emergency message (error code != 0)
  drive_fault,        ///< statusword fault bit
  drive_disabled,     ///< a drive left Operation enabled without a fault
  tpdo_missing,       ///< a TPDO missed tpdo_timeout_cycles SYNCs in a row
  bus_off,            ///< the CAN controller reported bus-off
  send_failed,        ///< the kernel refused a frame (interface down, ...)
  receive_failed,     ///< the socket failed
  position_overflow,  ///< a command does not fit the drive's int32 counts
  not_active,         ///< read/write before activate
};
[[nodiscard]] const char* to_string(CanFault f) noexcept;

/// How the backend stops the drives after a fault of this class.
enum class StopReaction : std::uint8_t {
  controller_stop,   ///< the bus works: the drives follow the controller's jerk-limited stop
  drive_quick_stop,  ///< it does not: every drive gets quick stop (0x0002) and brakes itself
};
[[nodiscard]] StopReaction stop_reaction(CanFault f) noexcept;
[[nodiscard]] const char* to_string(StopReaction r) noexcept;

/// What the backend saw of one drive (control thread).
struct CanNodeStats {
  int node_id = 0;
  std::uint64_t tpdos = 0;       ///< TPDOs decoded
  std::uint64_t late_tpdos = 0;  ///< cycles in which a configured TPDO had not arrived by read
  std::uint64_t heartbeats = 0;
  std::uint64_t emcys = 0;
  std::uint16_t last_emcy_code = 0;
  std::uint16_t statusword = 0;
  cia402::State state = cia402::State::unknown;
  canopen::NmtState nmt = canopen::NmtState::boot_up;
  bool nmt_seen = false;
  std::int32_t position_counts = 0;
  std::int32_t velocity_counts_s = 0;
  std::int32_t target_counts = 0;  ///< last target sent
  /// 0x1018 as read at configure (only when can.yaml gives an expected identity).
  bool identity_read = false;
  std::uint32_t vendor_id = 0;
  std::uint32_t product_code = 0;
  std::uint32_t revision = 0;
  /// 0x60FD digital inputs read after reaching Switched on (sto_input_mask != 0).
  std::uint32_t digital_inputs = 0;
  bool sto_active = false;  ///< 0x60FD & sto_input_mask != 0 at the last switch_on()
};

struct CanBusStats {
  SocketCanCounters socket{};
  std::uint64_t cycles = 0;        ///< write() calls that sent a SYNC
  std::uint64_t malformed = 0;     ///< frames of ours that did not decode (length, content)
  std::uint64_t unknown = 0;       ///< frames on identifiers we do not consume
  std::uint64_t bus_errors = 0;    ///< controller error frames (all kinds)
  std::uint64_t bus_warnings = 0;  ///< error-passive / warning reports (not latched)
  std::uint64_t tx_would_block = 0;
  /// Cycles in which at least one drive's TPDO was not there by the next read (a missed SYNC
  /// response); the sustained-rate figure.
  std::uint64_t late_cycles = 0;
};

/// What the backend reports for the gripper, which is not on the drive bus.
enum class CanGripper : std::uint8_t {
  none,   ///< every command is done at once, holding stays false
  ideal,  ///< an ideal stand-in: busy for one cycle, then done; holding after a close
};

/// Tuning beyond can.yaml.
struct CanHardwareOptions {
  /// The control loop's period (0 = the bus period). The bus runs one SYNC cycle every
  /// round(bus period / control period) writes, so a 1 kHz loop drives a 250 Hz bus; a control
  /// period longer than the bus period makes the bus run at the control rate.
  std::chrono::nanoseconds control_period{0};
  CanGripper gripper = CanGripper::none;
  int sdo_attempts = 0;  ///< tries per SDO request (0 = can.yaml's sdo_attempts)
  /// Longest wait for a drive's first TPDO after NMT start.
  std::chrono::milliseconds first_tpdo_timeout{2000};
  /// Socket receive buffer [byte] (0 = kernel default).
  int receive_buffer_bytes = 1 << 20;
  /// The robot's joint limits [rad] (kr210.yaml), for the drive-side software position limits
  /// (0x607D) and the start-up check of absolute-encoder joints (homing: none). Without them
  /// neither is done.
  bool have_joint_limits = false;
  std::array<double, hal::kNumJoints> joint_lower_rad{};
  std::array<double, hal::kNumJoints> joint_upper_rad{};
};

class CanHardware final : public hal::HardwareInterface {
 public:
  /// Validates nothing and opens nothing yet (configure does). Throws std::invalid_argument on a
  /// node whose unit scale is zero.
  explicit CanHardware(config::CanConfig config, CanHardwareOptions options = {});
  ~CanHardware() override;

  [[nodiscard]] const char* name() const noexcept override { return "can"; }

  [[nodiscard]] hal::Status configure() override;
  /// switch_on(), enable_operation(), then homing of the joints with homing.on_start_up.
  [[nodiscard]] hal::Status activate() override;
  /// Set-up thread, after configure(): NMT start and every drive to Switched on, powered but not
  /// enabled (a drive in fault is handled as activate() describes). Then, with sto_input_mask,
  /// 0x60FD of each drive is read: node_stats(j).sto_active; and each joint with homing: none has
  /// its position checked against the joint limits (a wrong zero_offset_counts or a lost
  /// absolute position fails here, naming the joint). On failure every drive is disabled.
  [[nodiscard]] hal::Status switch_on();
  /// After switch_on(): every drive to Operation enabled. A drive with STO active is refused
  /// before anything is commanded ("STO active on node N"); a drive that stays in Switched on
  /// without showing STO is named with "Safe Torque Off may be active". On failure every drive
  /// is disabled. On success the cycle may start (read/write), as after activate().
  [[nodiscard]] hal::Status enable_operation();
  /// After enable_operation(), before the cycle starts: homes one joint (0-based) in CiA 402
  /// homing mode (0x6060 = 6; 0x6098 method, 0x6099 speeds, 0x609A acceleration, 0x607C offset,
  /// each read back), starts it with controlword bit 4 and waits for statusword bit 12 (homing
  /// attained) with bit 10 and without bit 13 (homing error), up to homing.timeout_ms; then mode
  /// 8 (CSP) again. The other drives hold their position. On failure every drive is disabled and
  /// the message names the joint, the method and what the statusword said.
  [[nodiscard]] hal::Status home(int joint, const config::CanHoming& homing);

  /// Commissioning access without a bring-up (kr210ctl drives disable / reset-fault): opens the
  /// socket if needed. Set-up thread; throws std::runtime_error with the message.
  void open();
  /// One SDO read / write (retried per sdo_attempts, the write read back) of joint 0..5's drive.
  /// Set-up thread, never while the cycle runs; throws std::runtime_error naming the node.
  [[nodiscard]] std::uint32_t read_object(int joint, std::uint16_t index, std::uint8_t sub);
  void write_object(int joint, std::uint16_t index, std::uint8_t sub, std::uint8_t size,
                    std::uint32_t value, bool check_readback = true);
  /// NMT command to every node (0) or one, on the open socket. Throws on a send failure.
  void nmt(canopen::NmtCommand command, canopen::NodeId node);
  [[nodiscard]] hal::Status deactivate() override;
  [[nodiscard]] hal::Status shutdown() override;

  [[nodiscard]] hal::ReturnType read(hal::Duration time, hal::Duration period) noexcept override;
  [[nodiscard]] hal::ReturnType write(hal::Duration time, hal::Duration period) noexcept override;

  /// True when a joint has a brake (drive- or master-managed).
  [[nodiscard]] bool supports_hold() const noexcept override;
  /// can.yaml hold_after_s with hold_with_brake: true, else 0.
  [[nodiscard]] double hold_after_s() const noexcept override;
  [[nodiscard]] bool request_hold(bool hold) noexcept override;
  [[nodiscard]] hal::HoldState hold_state() const noexcept override { return hold_state_; }
  /// Whether the master currently sends the master-managed brakes released (control thread).
  [[nodiscard]] bool brakes_released() const noexcept { return brakes_released_; }

  /// True after a fault whose reaction is controller_stop (stop_reaction()): the other drives
  /// keep following the controller's jerk-limited stop.
  [[nodiscard]] bool commands_followed_after_error() const noexcept override {
    return fault_ != CanFault::none && stop_reaction(fault_) == StopReaction::controller_stop;
  }
  [[nodiscard]] CanFault fault() const noexcept { return fault_; }
  /// Joint index 0..5 of the latched fault, -1 when it concerns the bus.
  [[nodiscard]] int fault_joint() const noexcept { return fault_joint_; }
  [[nodiscard]] CanBusStats stats() const noexcept;
  [[nodiscard]] const CanNodeStats& node_stats(int joint) const noexcept {
    return nodes_[static_cast<std::size_t>(joint)].stats;
  }
  [[nodiscard]] const config::CanConfig& config() const noexcept { return config_; }

  /// The crash stop (hal::HardwareInterface::emergency_stop()), async-signal-safe (send(2) on the
  /// open socket, nanosleep; no allocation, no lock), from any thread while the control thread may
  /// be anywhere: halts the cycle (write() and the set-up cycles send no RPDO or SYNC any more),
  /// waits up to 5 ms for a cycle already sending to finish, then quick stop (0x0002, the last
  /// target, brakes engaged) and a SYNC to every drive, kEmergencyPauseMs later disable voltage
  /// (0x0000) and a SYNC, then NMT pre-operational. False without a socket.
  bool emergency_stop() noexcept override;
  static constexpr int kEmergencyPauseMs = 20;
  /// Set-up thread, after activate(): what the activation did that a user should know (a fault
  /// reset allowed by fault_reset_at_startup, with the node and its error code); empty if nothing.
  /// activate() also writes it to stderr as "can: warning: ...".
  [[nodiscard]] const std::string& start_up_notes() const noexcept { return start_up_notes_; }
  /// Test only: KR210_TEST_CRASH ("segv", "abort", "throw", "overflow" or "segv-thread",
  /// optionally "@SECONDS")
  /// makes the control thread crash in write() that long after activation, as a fault in the loop
  /// would (overflow: a runaway recursion until the stack ends).
  /// Kind 5 ("segv-thread"): another thread of the process crashes instead, while the control
  /// loop goes on (as a request thread of serve would).
  void set_test_crash(int kind, double after_s);

 private:
  /// What a mapped PDO entry carries.
  enum class Field : std::uint8_t {
    other,
    statusword,
    position_actual,
    velocity_actual,
    controlword,
    target_position,
    target_velocity,
    digital_outputs,  ///< 0x60FE sub 1: bit 0 the master-managed brake (1 = engage)
  };
  struct Pdo {
    int number = 1;
    std::uint32_t cob_id = 0;
    canopen::PdoMapping mapping;
    std::array<Field, canopen::kMaxPdoEntries> fields{};
    bool fresh = false;  // received since the last read
    int missed = 0;      // SYNCs in a row without it
  };
  struct Node {
    int joint = 0;  // 0-based
    canopen::NodeId id = 1;
    JointScale scale;
    std::array<Pdo, 4> tpdo{};
    std::array<Pdo, 4> rpdo{};
    int tpdo_count = 0;
    int rpdo_count = 0;
    bool have_status = false;
    bool have_position = false;
    hal::Duration last_heartbeat{0};
    std::chrono::steady_clock::time_point last_rx{};  // any frame of this node (deactivate)
    cia402::DriveStateMachine machine{std::chrono::seconds(5)};
    CanNodeStats stats;
    std::int32_t hold_target_counts = 0;  // the target while holding on the brakes
  };

  // Set-up helpers (throw std::runtime_error with the message for Status).
  void open_socket();
  void configure_node(Node& node);
  void check_identity(Node& node);
  void check_modes(Node& node);
  void write_safety_layer(Node& node);
  void write_setup_list(const Node& node, const std::vector<config::CanSdoWrite>& list);
  /// Runs every drive's state machine towards `target` (set-up cycles); returns the failure
  /// text, empty when every drive reached it.
  std::string drive_all_to(cia402::Target target);
  void finish_activation();
  bool switched_on_ = false;
  int homing_joint_ = -1;  // joint whose controlword carries bit 4 (homing operation start)
  bool homing_start_ = false;
  void sdo_write(const Node& node, std::uint16_t index, std::uint8_t sub, std::uint8_t size,
                 std::uint32_t value, bool check_readback = true);
  std::uint32_t sdo_read(const Node& node, std::uint16_t index, std::uint8_t sub);
  [[nodiscard]] int sdo_attempts() const noexcept {
    return options_.sdo_attempts > 0 ? options_.sdo_attempts : config_.sdo_attempts;
  }
  /// One expedited request as a message: the answer, or an abort message after every attempt;
  /// throws when the node does not answer (can_sdo.cpp).
  canopen::SdoMessage sdo_transfer(const Node& node, const canopen::SdoMessage& request);
  /// Any object as bytes (segmented when longer than 4), with the retries of sdo_read; throws
  /// naming the node, the object and the abort code with its name.
  std::vector<std::uint8_t> sdo_read_bytes(const Node& node, std::uint16_t index, std::uint8_t sub);
  void sdo_write_bytes(const Node& node, std::uint16_t index, std::uint8_t sub,
                       std::span<const std::uint8_t> data);
  class HardwareSdoLink;  // the SdoLink over bus_ (can_sdo.cpp)
  [[nodiscard]] SdoResult sdo_try(const Node& node, std::uint16_t index, std::uint8_t sub,
                                  bool upload, std::span<const std::uint8_t> data);
  [[nodiscard]] std::string sdo_failure(const Node& node, const char* what, std::uint16_t index,
                                        std::uint8_t sub, const SdoResult& result) const;
  void send_or_throw(const Frame& frame, const char* what);
  void send_nmt(canopen::NmtCommand command, canopen::NodeId node);
  /// Runs set-up cycles (RPDOs from the state machines + SYNC) until `done` or `timeout`.
  template <typename Done>
  bool run_setup_cycles(Done&& done, std::chrono::nanoseconds timeout);
  void setup_cycle(hal::Duration now, bool enabling);

  // Cycle helpers (noexcept, allocation free).
  void drain(hal::Duration now) noexcept;
  void handle_frame(const Frame& frame, hal::Duration now) noexcept;
  void handle_tpdo(Node& node, int pdo_number, const Frame& frame, hal::Duration now) noexcept;
  void send_rpdos(Node& node, std::uint16_t controlword, std::int32_t target,
                  std::int32_t velocity) noexcept;
  bool send_sync() noexcept;
  void update_gripper() noexcept;
  // Brakes (can_brakes.cpp).
  /// 0x60FE sub 1 for `node` with `controlword` about to be sent.
  [[nodiscard]] std::uint32_t brake_outputs(const Node& node,
                                            std::uint16_t controlword) const noexcept;
  /// One bus cycle of the hold: phases, controlwords and targets; false when a drive failed.
  void step_hold(hal::Duration now) noexcept;
  [[nodiscard]] bool hold_allows(cia402::State s) const noexcept;
  [[nodiscard]] int brake_delay_ms(bool release, bool master_only) const noexcept;
  /// Set-up thread: master-managed brakes engaged, engage_ms of set-up cycles holding position
  /// with the drives still enabled (before any disable).
  void engage_brakes_before_disable();
  void send_master_heartbeat_if_due() noexcept;
  /// Set-up thread: disable voltage to every drive for `cycles` set-up cycles, then NMT
  /// pre-operational; never throws (the failure paths call it).
  void disable_all_best_effort(int cycles) noexcept;
  void read_error_code_into(Node& node, std::string& text);
  void maybe_test_crash() noexcept;
  void emergency_send(std::uint16_t controlword) noexcept;
  template <typename... Args>
  void latch(CanFault fault, int joint, const char* format, Args... args) noexcept;
  [[nodiscard]] std::string node_name(const Node& node) const;

  config::CanConfig config_;
  CanHardwareOptions options_;
  std::optional<SocketCan> bus_;
  std::array<Node, hal::kNumJoints> nodes_{};
  std::array<std::int8_t, canopen::kMaxNodeId + 1> joint_of_node_{};  // -1: not ours
  bool configured_ = false;
  bool active_ = false;
  bool monitoring_ = false;  // active checks on (after activate)
  bool first_read_ = true;   // heartbeat timers start at the first read
  int bus_divider_ = 1;      // writes per bus cycle
  int writes_in_cycle_ = 0;  // writes since the last SYNC
  hal::GripperAction gripper_action_ = hal::GripperAction::hold;
  std::uint64_t syncs_sent_ = 0;
  std::uint64_t syncs_at_last_read_ = 0;
  CanFault fault_ = CanFault::none;
  int fault_joint_ = -1;
  CanBusStats stats_{};
  std::chrono::steady_clock::time_point next_master_heartbeat_{};
  // Between activate() and the first write() (the caller may plan for seconds before it starts
  // its loop) a set-up thread keeps the master's heartbeat going; the cycle takes over at its
  // first write() and the thread ends. A process that dies in that window stops both.
  std::thread heartbeat_bridge_;
  std::atomic<bool> cycle_started_{false};
  void start_heartbeat_bridge();
  void stop_heartbeat_bridge() noexcept;
  std::chrono::steady_clock::time_point active_since_{};
  std::string start_up_notes_;
  // Brakes: whether master-managed ones are sent released, and the hold (control thread).
  bool brakes_released_ = false;
  hal::HoldState hold_state_ = hal::HoldState::released;
  bool hold_wanted_ = false;
  enum class HoldPhase : std::uint8_t {
    none,
    closing,
    disabling,
    settling,
    held,
    enabling,
    opening
  };
  HoldPhase hold_phase_ = HoldPhase::none;
  hal::Duration hold_phase_until_{0};
  bool hold_failed_ = false;
  int test_crash_kind_ = 0;  // 0 none, 1 segv, 2 abort, 3 throw, 4 stack overflow, 5 other thread
  // Threads inside a cycle that sends (write(), setup_cycle()): emergency_stop() waits for them.
  std::atomic<int> sending_{0};
  class Sending;
  double test_crash_after_s_ = 0.0;
};

}  // namespace kr210::can_backend
