// kr210ctl can-check [--interface NAME] [--listen S]
//
// Diagnoses the SocketCAN path the `can` backend uses: opens the interface as the backend does
// (raw socket, error frames, timestamps, CAN FD when the MTU is 72) and says why it cannot
// (no AF_CAN in this kernel: run it in the guest, tools/vcan-vm -- build/default/tools/kr210ctl
// can-check; interface missing or down; not CAN). With --listen it counts the frames seen for S
// seconds by CANopen class, e.g. while kr210-drives runs. Exit 0 when the interface opens, 1
// otherwise (no SocketCAN, interface missing or down: the machine fails the check, as run and
// pick-place exit 1 for it), 2 on bad arguments.
#include "cli_util.hpp"
#include "command.hpp"
#include "kr210/can_backend/canopen.hpp"
#include "kr210/can_backend/socketcan.hpp"

#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <string>

namespace kr210::cli {
namespace {

struct CanCheckOptions {
  std::string interface = "vcan0";
  double listen_s = 0.0;
};

const char* class_name(std::uint32_t id) {
  switch (can_backend::canopen::classify(id).cls) {
    case can_backend::canopen::CobClass::nmt:
      return "NMT";
    case can_backend::canopen::CobClass::sync:
      return "SYNC";
    case can_backend::canopen::CobClass::emcy:
      return "EMCY";
    case can_backend::canopen::CobClass::time:
      return "TIME";
    case can_backend::canopen::CobClass::tpdo:
      return "TPDO";
    case can_backend::canopen::CobClass::rpdo:
      return "RPDO";
    case can_backend::canopen::CobClass::sdo_tx:
      return "SDO response";
    case can_backend::canopen::CobClass::sdo_rx:
      return "SDO request";
    case can_backend::canopen::CobClass::heartbeat:
      return "heartbeat";
    default:
      return "other";
  }
}

int run_can_check(const CanCheckOptions& opt) {
  can_backend::SocketCanOptions o;
  o.interface = opt.interface;
  auto opened = can_backend::SocketCan::open(o);
  if (!opened) {
    std::printf("can-check: %s\n", opened.error.c_str());
    return kExitFailure;
  }
  can_backend::SocketCan& bus = *opened.socket;
  std::printf("can-check: %s open: mtu %d, CAN FD %s, error frames on, kernel timestamps on\n",
              bus.interface().c_str(), bus.mtu(), bus.fd_enabled() ? "enabled" : "off");
  if (opt.listen_s <= 0.0) {
    return kExitOk;
  }
  std::map<std::string, std::uint64_t> counts;
  std::uint64_t bus_errors = 0;
  const auto end = std::chrono::steady_clock::now() +
                   std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                       std::chrono::duration<double>(opt.listen_s));
  can_backend::Frame f;
  std::chrono::nanoseconds stamp{};
  while (std::chrono::steady_clock::now() < end) {
    if (!bus.wait_readable(std::chrono::milliseconds(10))) {
      continue;
    }
    for (auto r = bus.receive(f, stamp); r != can_backend::RxResult::none;
         r = bus.receive(f, stamp)) {
      if (r == can_backend::RxResult::frame) {
        ++counts[class_name(f.id)];
      } else if (r == can_backend::RxResult::error_frame) {
        ++bus_errors;
        std::printf("can-check: error frame: %s\n", can_backend::describe_bus_error(f));
      } else {
        std::printf("can-check: receive failed (errno %d)\n", bus.last_errno());
        return kExitFailure;
      }
    }
  }
  for (const auto& [kind, n] : counts) {
    std::printf("can-check: %-12s %llu frames\n", kind.c_str(), static_cast<unsigned long long>(n));
  }
  const auto c = bus.counters();
  std::printf("can-check: %llu frames, %llu error frames, %llu dropped in %.1f s\n",
              static_cast<unsigned long long>(c.received),
              static_cast<unsigned long long>(bus_errors),
              static_cast<unsigned long long>(c.dropped), opt.listen_s);
  return kExitOk;
}

const Registrar cmd_vcan_registrar{
    "can-check", "check the SocketCAN interface the can backend uses, optionally count its traffic",
    [](CLI::App& app) -> Runner {
      auto opt = std::make_shared<CanCheckOptions>();
      app.add_option("--interface", opt->interface, "CAN interface")->capture_default_str();
      app.add_option("--listen", opt->listen_s, "count frames for this many seconds")
          ->check(real_in(0.0, 3600.0, "s"));
      return [opt] { return run_can_check(*opt); };
    }};

}  // namespace
}  // namespace kr210::cli
