#pragma once
/// kr210::can_backend::DriveEmulator: one emulated CiA 402 drive (a CANopen slave), sans-I/O.
///
/// Feed it every frame seen on the bus with on_frame(frame, now) and collect what it sends with
/// poll(now, out). It implements: NMT slave (boot-up, pre-operational / operational / stopped,
/// reset node / communication), the heartbeat producer (0x1017), an expedited SDO server over its
/// object dictionary (od.hpp), SYNC-driven RPDOs and TPDOs per the mapping in the dictionary
/// (Operational only; an RPDO is applied at the next SYNC, as CiA 301 synchronous PDOs are), the
/// drive side of the CiA 402 power state machine, and an axis model in cyclic synchronous position
/// mode: the position follows the target with a first-order lag under a velocity limit.
///
/// Identity (DriveIdentity): 0x1018, device name and versions (segmented SDO when longer than 4
/// bytes), supported modes 0x6502, the error history 0x1003 (every EMCY with a code), the vendor
/// objects of od.hpp with their access rights. The SDO server does expedited and segmented
/// transfers (one at a time; block transfer is answered with abort 0x05040001).
///
/// Fault injection (all seeded, deterministic): drop a fraction of the frames it sends, corrupt a
/// fraction (one payload bit flipped, or the length cut by one byte), release TPDOs N SYNC cycles
/// late and SDO responses N interpolation periods (0x60C2) late (there are no SYNCs during an SDO
/// configuration), enter fault at time T or T after first enabling (EMCY 0x80 + id, 0x603F,
/// 0x1001, statusword fault bit), stop the heartbeat at time T, refuse to leave switch on disabled.
///
/// Holding brakes (CommissioningModel): drive-managed (opens release_ms after the enable, setpoints
/// before that ignored) or master-managed through 0x60FE sub 1 with release and engage delays,
/// dropping with the power stage; brake_open() and object 0x2102 tell where it is.
///
/// Watchdog of the master (CiA 301 heartbeat consumer, CiA 402 abort connection): with 0x1016
/// sub 1 = (node << 16) | ms set, the consumer arms at the first heartbeat of that node; while NMT
/// operational, a silence longer than ms sends EMCY 0x8130 once and reacts per 0x6007 (1 fault,
/// 2 disable voltage, 3 quick stop: Quick stop active, then per 0x605A Switch on disabled or stay).
/// A new heartbeat re-arms it.
///
/// Sources: drive_emulator.cpp (set-up, NMT, PDOs, watchdog, frames in and out),
/// emulator_cia402.cpp (state machine, faults, axis), emulator_sdo.cpp (SDO server);
/// emulator_internal.hpp shares helpers.
///
/// Construction is set-up code (throws std::invalid_argument); on_frame and poll are noexcept and
/// allocation free. One thread uses an emulator at a time.

#include "kr210/can_backend/canopen.hpp"
#include "kr210/can_backend/cia402.hpp"
#include "kr210/can_backend/frame.hpp"
#include "kr210/can_backend/od.hpp"
#include "kr210/can_backend/sdo.hpp"
#include "kr210/config/can.hpp"

#include <array>
#include <chrono>
#include <cstdint>
#include <optional>
#include <random>
#include <span>
#include <string>

namespace kr210::can_backend {

using Duration = std::chrono::nanoseconds;

struct FaultPlan {
  double drop_probability = 0.0;       ///< each frame sent is lost with this probability
  double corrupt_probability = 0.0;    ///< each frame sent is corrupted with this probability
  std::uint32_t delay_cycles = 0;      ///< SDO responses and TPDOs go out this many SYNCs late
  std::optional<Duration> fault_at;    ///< enter fault at this time (once)
  std::optional<Duration> silence_at;  ///< no heartbeat from this time on
  /// Enter fault this long after first reaching Operation enabled (a fault during motion).
  std::optional<Duration> fault_after_enabled;
  bool refuse_enable = false;               ///< ignore shutdown: stay in switch on disabled
  std::uint16_t fault_error_code = 0x2310;  ///< EMCY / 0x603F code of the injected fault
  std::uint64_t seed = 1;                   ///< for drop and corrupt
};

/// One PDO of the drive at boot (as a stored DCF would set it).
struct EmulatedPdo {
  std::uint8_t number = 1;             ///< 1..4
  std::uint8_t transmission_type = 1;  ///< 1..240: every n-th SYNC
  canopen::PdoMapping mapping;
};

struct AxisModel {
  double max_velocity_counts_s = 5.0e6;  ///< velocity limit
  double time_constant_s = 0.01;         ///< first-order lag of position to target (0 = none)
  std::int32_t initial_position_counts = 0;
  std::int32_t target_window_counts = 100;  ///< statusword bit 10 within this distance
};

/// The drive's commissioning inputs (kr210-drives --sto, and the homing switches).
struct CommissioningModel {
  /// Safe Torque Off input active: the drive configures and switches on but does not enable;
  /// 0x60FD bit 3 (kStoInputBit) reads 1.
  bool sto = false;
  /// Homing methods 17 / 18 find their limit switch this far from where the search started.
  double home_switch_distance = 200000.0;
  /// A drive-managed holding brake (can.yaml brake: {mode: drive}): it opens release_ms after
  /// Operation enabled is reached; setpoints before that are ignored (the axis holds), as on a
  /// real drive. It closes on leaving Operation enabled.
  bool drive_brake = false;
  int brake_release_ms = 0;
  /// A master-managed holding brake (brake: {mode: master}): 0x60FE sub 1 bit 0 (physical
  /// outputs, mapped in an RPDO) set engages it, cleared releases it; the brake is open
  /// brake_release_ms after the output was cleared and closed brake_engage_ms after it was set.
  /// The output drops (the brake engages) whenever the drive leaves Operation enabled, a fault
  /// or the master's heartbeat watchdog included: real drives wire the brake output through the
  /// power stage's enable, so a master that dies cannot leave a brake open. While closed the
  /// axis does not move; a target away from it shows as a following error (0x6065 / 0x6066,
  /// EMCY 0x8611) and is counted (EmulatorCounters::setpoints_against_brake).
  bool master_brake = false;
  int brake_engage_ms = 0;
};
/// Vendor object of the emulated drive: 0x2102 sub 0, UNSIGNED8, read-only, mappable: 1 while
/// the holding brake is open (or there is none), 0 while it is closed or moving.
inline constexpr std::uint16_t kObjBrakeOpen = 0x2102;
/// 0x60FE digital outputs: sub 1 physical outputs, bit 0 = brake (1 = engage), CiA 402.
inline constexpr std::uint16_t kObjDigitalOutputs = 0x60FE;
inline constexpr std::uint32_t kBrakeOutputBit = 1u << 0;
/// The 0x60FD bit the emulated drive shows its STO input in (can.yaml sto_input_mask).
inline constexpr std::uint32_t kStoInputBit = 1u << 3;

/// What the drive says about itself: 0x1018 identity, 0x1008/0x1009/0x100A strings (each up to
/// od::kMaxStringBytes; longer than 4 bytes they are read by segmented SDO), 0x6502.
struct DriveIdentity {
  std::uint32_t vendor_id = 0x00000A1B;     ///< no registered CiA vendor: an emulator's own
  std::uint32_t product_code = 0x00402210;  ///< "402" servo, KR210 axis drive
  std::uint32_t revision = 0x00010002;      ///< major 1, minor 2
  std::uint32_t serial = 0;                 ///< 0: 0x20260000 + node id
  std::string device_name = "kr210-drives CiA 402 servo (emulated)";
  std::string hardware_version = "emulated rev B";
  std::string software_version = "kr210-drives 1.2";
  /// 0x6502: bit 7 CSP and bit 5 homing (emulated: methods 17, 18, 35, 37); 0 pp, ...
  std::uint32_t supported_modes = (1u << 7) | (1u << 5);
};

struct DriveEmulatorConfig {
  canopen::NodeId node = 1;
  DriveIdentity identity;
  std::uint16_t heartbeat_ms = 100;  ///< 0x1017 at boot (0 = no heartbeat)
  std::array<EmulatedPdo, 4> rpdo{};
  std::uint8_t rpdo_count = 0;
  std::array<EmulatedPdo, 4> tpdo{};
  std::uint8_t tpdo_count = 0;
  bool fd = false;  ///< send TPDOs as CAN FD frames
  AxisModel axis;
  FaultPlan faults;
  CommissioningModel commissioning;
};

/// The emulator configuration of joint 1..6 of a can.yaml (mappings, heartbeat, node id).
/// Set-up code: throws std::invalid_argument on a mapping it cannot serve.
[[nodiscard]] DriveEmulatorConfig emulator_config(const config::CanConfig& config, int joint);

/// Counters of what the emulator did, for tests and the executable's summary.
struct EmulatorCounters {
  std::uint64_t received = 0;         ///< frames handed to on_frame
  std::uint64_t sent = 0;             ///< frames handed out by poll
  std::uint64_t dropped = 0;          ///< lost by fault injection
  std::uint64_t corrupted = 0;        ///< corrupted by fault injection
  std::uint64_t outbox_overflow = 0;  ///< lost because poll was not called often enough
  std::uint64_t sdo_requests = 0;
  std::uint64_t sdo_aborts = 0;
  std::uint64_t rpdo_errors = 0;  ///< RPDOs of the wrong length (EMCY 0x8210 sent)
  std::uint64_t syncs = 0;
  std::uint64_t watchdog_trips = 0;  ///< the master's heartbeat missed (0x1016): EMCY 0x8130
  /// SYNC cycles in which the drive was enabled with its master-managed brake closed and a
  /// target more than target_window_counts away: a master commanding motion against the brake.
  std::uint64_t setpoints_against_brake = 0;
  std::uint64_t brake_engagements = 0;  ///< master-managed brake: closings completed
  std::uint64_t brake_releases = 0;     ///< master-managed brake: openings completed
};

class DriveEmulator {
 public:
  static constexpr std::size_t kOutboxCapacity = 64;

  explicit DriveEmulator(const DriveEmulatorConfig& config);
  DriveEmulator(const DriveEmulator&) = delete;
  DriveEmulator& operator=(const DriveEmulator&) = delete;
  DriveEmulator(DriveEmulator&&) = default;
  DriveEmulator& operator=(DriveEmulator&&) = default;

  /// A frame seen on the bus at `now` (including frames of other nodes: ignored).
  void on_frame(const Frame& frame, Duration now) noexcept;

  /// Frames the drive sends by `now`, at most out.size(); the rest stay queued. Also runs the
  /// time-driven parts (boot, heartbeat, injected faults). Returns the number written.
  [[nodiscard]] std::size_t poll(Duration now, std::span<Frame> out) noexcept;

  [[nodiscard]] canopen::NodeId node() const noexcept { return config_.node; }
  [[nodiscard]] canopen::NmtState nmt_state() const noexcept { return nmt_; }
  [[nodiscard]] cia402::State state() const noexcept { return state_; }
  [[nodiscard]] std::uint16_t statusword() const noexcept;
  [[nodiscard]] std::int32_t position_counts() const noexcept;
  [[nodiscard]] std::int32_t target_counts() const noexcept;
  [[nodiscard]] const od::ObjectDictionary& dictionary() const noexcept { return od_; }
  [[nodiscard]] const EmulatorCounters& counters() const noexcept { return counters_; }
  /// The holding brake is open (true also without a brake); 0x2102 reads the same.
  [[nodiscard]] bool brake_open() const noexcept;

  /// Enters fault now (as FaultPlan::fault_at does at its time).
  void inject_fault(Duration now) noexcept;

 private:
  struct Pending {
    Frame frame;
    std::uint64_t release_sync = 0;  // sent once syncs >= this
    Duration release_at{0};          // or once now >= this (0: only by SYNC)
  };
  class Outbox {
   public:
    [[nodiscard]] bool push(const Frame& f, std::uint64_t release,
                            Duration release_at = Duration{0}) noexcept;
    [[nodiscard]] bool front_ready(std::uint64_t syncs, Duration now) const noexcept;
    [[nodiscard]] const Frame& front() const noexcept { return items_[head_].frame; }
    void pop() noexcept;
    [[nodiscard]] bool empty() const noexcept { return size_ == 0; }
    void clear() noexcept { head_ = size_ = 0; }

   private:
    std::array<Pending, kOutboxCapacity> items_{};
    std::size_t head_ = 0;
    std::size_t size_ = 0;
  };

  void boot(Duration now) noexcept;
  void reset_communication() noexcept;
  void configure_pdos_from(const DriveEmulatorConfig& config);
  void reload_pdos() noexcept;
  void handle_nmt(const Frame& frame, Duration now) noexcept;
  void handle_sync(Duration now) noexcept;
  void handle_rpdo(const Frame& frame, int pdo) noexcept;
  void handle_sdo(const Frame& frame, Duration now) noexcept;
  [[nodiscard]] canopen::SdoAbort sdo_download(const canopen::SdoMessage& m) noexcept;
  [[nodiscard]] canopen::SdoAbort sdo_download_bytes(std::uint16_t index, std::uint8_t sub,
                                                     std::span<const std::uint8_t> data) noexcept;
  void send_sdo(const sdo::SdoFrame& response, Duration now) noexcept;
  void sdo_abort_reply(std::uint16_t index, std::uint8_t sub, canopen::SdoAbort code,
                       Duration now) noexcept;
  void record_error(std::uint16_t code) noexcept;
  void apply_controlword(std::uint16_t controlword) noexcept;
  void enter_state(cia402::State s) noexcept;
  void step_axis(double dt_s) noexcept;
  void update_objects() noexcept;
  void send_now(const Frame& f) noexcept;
  void send_delayed(const Frame& f) noexcept;
  void send_sdo_response(const Frame& f, Duration now) noexcept;
  void check_watchdog(Duration now) noexcept;
  void send_emcy(std::uint16_t code, std::uint8_t error_register) noexcept;
  // Commissioning (emulator_commissioning.cpp).
  void add_commissioning_objects();
  [[nodiscard]] bool sto_blocks(cia402::State from, cia402::State next) const noexcept;
  [[nodiscard]] canopen::SdoAbort commissioning_sdo_check(
      const canopen::SdoMessage& m) const noexcept;
  void on_commissioning_controlword(std::uint16_t controlword, std::uint16_t previous) noexcept;
  [[nodiscard]] std::uint16_t commissioning_statusword(std::uint16_t sw) const noexcept;
  /// One axis step of homing (mode 6) or of the CSP limits; true when it moved the axis itself.
  bool step_commissioning(double dt_s) noexcept;
  struct HomingRun {
    bool active = false;
    bool attained = false;
    bool error = false;
    std::int8_t method = 0;
    double start_counts = 0.0;
  };
  HomingRun homing_;
  bool brake_open_ = false;
  std::optional<Duration> brake_opens_at_;
  // Master-managed brake: where it is, where the output wants it, and when it gets there.
  bool master_brake_closed_ = true;
  bool master_brake_closing_ = true;
  Duration master_brake_at_{0};
  void update_master_brake() noexcept;
  bool limit_active_ = false;
  std::optional<Duration> following_error_since_;

  DriveEmulatorConfig config_;
  od::ObjectDictionary od_;
  od::ObjectDictionary initial_od_;  // power-on values, for NMT resets
  std::mt19937_64 rng_;
  canopen::NmtState nmt_ = canopen::NmtState::boot_up;
  bool booted_ = false;
  cia402::State state_ = cia402::State::not_ready_to_switch_on;
  std::uint16_t last_controlword_ = 0;
  double position_ = 0.0;  // [counts]
  double velocity_ = 0.0;  // [counts/s]
  double target_ = 0.0;    // [counts]
  bool fault_fired_ = false;
  std::optional<Duration> enabled_at_;
  Duration now_{0};  // the latest time seen by poll  // first time in Operation enabled
  // Heartbeat consumer of the master (0x1016 sub 1).
  bool watchdog_armed_ = false;
  bool watchdog_tripped_ = false;
  Duration master_heartbeat_at_{0};
  Duration next_heartbeat_{0};
  std::optional<Duration> last_sync_;
  // PDOs as configured in the dictionary (rebuilt when it changes).
  struct ActivePdo {
    bool valid = false;
    std::uint32_t cob_id = 0;
    std::uint8_t transmission_type = 1;
    canopen::PdoMapping mapping;
  };
  std::array<ActivePdo, 4> rpdos_{};
  std::array<ActivePdo, 4> tpdos_{};
  std::array<canopen::PdoValues, 4> rpdo_pending_{};
  std::array<bool, 4> rpdo_has_pending_{};
  // The segmented SDO transfer in progress (one at a time, as CiA 301 has one per server).
  struct SdoServerTransfer {
    bool active = false;
    bool upload = true;
    std::uint16_t index = 0;
    std::uint8_t sub = 0;
    bool toggle = false;
    std::size_t size = 0;  // bytes of the object (download: as announced)
    std::size_t offset = 0;
    std::array<std::uint8_t, od::kMaxStringBytes> data{};
    bool size_indicated = false;
  };
  SdoServerTransfer sdo_server_;
  Outbox now_box_;
  Outbox delayed_box_;  ///< PDOs late by delay_cycles SYNCs
  /// SDO answers late by delay_cycles periods or SYNCs: a box of their own, so that a PDO waiting
  /// for a SYNC that does not come (the master asks SDOs between SYNCs) never holds them back.
  Outbox delayed_sdo_box_;
  EmulatorCounters counters_;
};

}  // namespace kr210::can_backend
