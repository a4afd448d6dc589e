// The EMCY error code and SDO abort code names of CiA 301 (emergency error codes, SDO abort codes)
// and CiA 402 (drive profile error codes), in one table each.
#include "kr210/can_backend/error_names.hpp"

#include <algorithm>
#include <array>
#include <cstdio>

namespace kr210::can_backend::names {
namespace {

// Sorted by code; emcy_name() searches it by bisection. Class entries (0x2000, 0x2300, ...) name
// the codes of their class that have no entry of their own.
constexpr std::array kEmcy{
    EmcyName{0x0000, "error reset or no error"},
    EmcyName{0x1000, "generic error"},
    EmcyName{0x2000, "current"},
    EmcyName{0x2100, "current, device input side"},
    EmcyName{0x2110, "short circuit / earth leakage, input"},
    EmcyName{0x2120, "earth leakage, input"},
    EmcyName{0x2130, "short circuit, input"},
    EmcyName{0x2200, "current inside the device"},
    EmcyName{0x2300, "current, device output side"},
    EmcyName{0x2310, "continuous over-current"},
    EmcyName{0x2311, "continuous over-current No. 1"},
    EmcyName{0x2312, "continuous over-current No. 2"},
    EmcyName{0x2320, "short circuit / earth leakage, motor side"},
    EmcyName{0x2330, "earth leakage, motor side"},
    EmcyName{0x2340, "short circuit, motor side"},
    EmcyName{0x2350, "load level fault (I2t, thermal state)"},
    EmcyName{0x3000, "voltage"},
    EmcyName{0x3100, "mains voltage"},
    EmcyName{0x3110, "mains over-voltage"},
    EmcyName{0x3120, "mains under-voltage"},
    EmcyName{0x3130, "phase failure"},
    EmcyName{0x3200, "DC link voltage"},
    EmcyName{0x3210, "DC link over-voltage"},
    EmcyName{0x3220, "DC link under-voltage"},
    EmcyName{0x3230, "load error"},
    EmcyName{0x3300, "output voltage"},
    EmcyName{0x3310, "output over-voltage"},
    EmcyName{0x3400, "voltage of an auxiliary supply"},
    EmcyName{0x4000, "temperature"},
    EmcyName{0x4100, "ambient temperature"},
    EmcyName{0x4110, "excess ambient temperature"},
    EmcyName{0x4120, "too low ambient temperature"},
    EmcyName{0x4200, "device temperature"},
    EmcyName{0x4210, "excess temperature device"},
    EmcyName{0x4220, "too low temperature device"},
    EmcyName{0x4300, "drive temperature"},
    EmcyName{0x4310, "excess temperature drive"},
    EmcyName{0x4320, "too low temperature drive"},
    EmcyName{0x4400, "supply temperature"},
    EmcyName{0x4410, "excess temperature supply"},
    EmcyName{0x5000, "device hardware"},
    EmcyName{0x5100, "supply"},
    EmcyName{0x5110, "supply low voltage"},
    EmcyName{0x5200, "control"},
    EmcyName{0x5210, "measurement circuit"},
    EmcyName{0x5220, "computing circuit"},
    EmcyName{0x5300, "operating unit"},
    EmcyName{0x5400, "power section"},
    EmcyName{0x5410, "output stages"},
    EmcyName{0x5420, "chopper"},
    EmcyName{0x5430, "input stages"},
    EmcyName{0x5440, "contacts"},
    EmcyName{0x5450, "fuses"},
    EmcyName{0x5500, "data storage"},
    EmcyName{0x5530, "flash memory error"},
    EmcyName{0x6000, "device software"},
    EmcyName{0x6010, "software reset (watchdog)"},
    EmcyName{0x6100, "internal software"},
    EmcyName{0x6200, "user software"},
    EmcyName{0x6300, "data set"},
    EmcyName{0x6310, "loss of parameters"},
    EmcyName{0x6320, "parameter error"},
    EmcyName{0x7000, "additional modules"},
    EmcyName{0x7100, "power"},
    EmcyName{0x7110, "brake chopper"},
    EmcyName{0x7111, "failure brake chopper"},
    EmcyName{0x7112, "over-current brake chopper"},
    EmcyName{0x7113, "protective circuit brake chopper"},
    EmcyName{0x7120, "motor"},
    EmcyName{0x7121, "motor blocked"},
    EmcyName{0x7122, "motor error or commutation malfunction"},
    EmcyName{0x7123, "motor tilted"},
    EmcyName{0x7200, "measurement circuit"},
    EmcyName{0x7300, "sensor"},
    EmcyName{0x7301, "tacho fault"},
    EmcyName{0x7302, "tacho wrong polarity"},
    EmcyName{0x7303, "resolver 1 fault"},
    EmcyName{0x7304, "resolver 2 fault"},
    EmcyName{0x7305, "incremental sensor 1 fault"},
    EmcyName{0x7306, "incremental sensor 2 fault"},
    EmcyName{0x7307, "incremental sensor 3 fault"},
    EmcyName{0x7310, "speed"},
    EmcyName{0x7320, "position"},
    EmcyName{0x7400, "computation circuit"},
    EmcyName{0x7500, "communication"},
    EmcyName{0x7510, "serial interface No. 1"},
    EmcyName{0x7520, "serial interface No. 2"},
    EmcyName{0x7600, "data storage (external)"},
    EmcyName{0x8000, "monitoring"},
    EmcyName{0x8100, "communication"},
    EmcyName{0x8110, "CAN overrun (objects lost)"},
    EmcyName{0x8120, "CAN in error passive mode"},
    EmcyName{0x8130, "life guard error or heartbeat error"},
    EmcyName{0x8140, "recovered from bus off"},
    EmcyName{0x8150, "CAN-ID collision"},
    EmcyName{0x8200, "protocol error"},
    EmcyName{0x8210, "PDO not processed due to length error"},
    EmcyName{0x8220, "PDO length exceeded"},
    EmcyName{0x8230, "DAM MPDO not processed, destination object not available"},
    EmcyName{0x8240, "unexpected SYNC data length"},
    EmcyName{0x8250, "RPDO timeout"},
    EmcyName{0x8300, "torque control"},
    EmcyName{0x8311, "excess torque"},
    EmcyName{0x8312, "difficult start up"},
    EmcyName{0x8313, "standstill torque"},
    EmcyName{0x8321, "insufficient torque"},
    EmcyName{0x8331, "torque fault"},
    EmcyName{0x8400, "velocity speed controller"},
    EmcyName{0x8500, "position controller"},
    EmcyName{0x8600, "positioning controller"},
    EmcyName{0x8611, "following error"},
    EmcyName{0x8612, "reference limit"},
    EmcyName{0x8700, "sync controller"},
    EmcyName{0x8800, "winding controller"},
    EmcyName{0x8900, "process data monitoring"},
    EmcyName{0x8A00, "control"},
    EmcyName{0x9000, "external error"},
    EmcyName{0xF000, "additional functions"},
    EmcyName{0xF001, "deceleration"},
    EmcyName{0xF002, "sub-synchronous run"},
    EmcyName{0xF003, "stroke operation"},
    EmcyName{0xF004, "control"},
    EmcyName{0xFF00, "device specific"},
};

constexpr std::array kAbort{
    SdoAbortName{0x05030000, "toggle bit not alternated"},
    SdoAbortName{0x05040000, "SDO protocol timed out"},
    SdoAbortName{0x05040001, "client/server command specifier not valid or unknown"},
    SdoAbortName{0x05040002, "invalid block size"},
    SdoAbortName{0x05040003, "invalid sequence number"},
    SdoAbortName{0x05040004, "CRC error"},
    SdoAbortName{0x05040005, "out of memory"},
    SdoAbortName{0x06010000, "unsupported access to an object"},
    SdoAbortName{0x06010001, "attempt to read a write-only object"},
    SdoAbortName{0x06010002, "attempt to write a read-only object"},
    SdoAbortName{0x06020000, "object does not exist in the object dictionary"},
    SdoAbortName{0x06040041, "object cannot be mapped to the PDO"},
    SdoAbortName{0x06040042, "mapped objects would exceed the PDO length"},
    SdoAbortName{0x06040043, "general parameter incompatibility"},
    SdoAbortName{0x06040047, "general internal incompatibility in the device"},
    SdoAbortName{0x06060000, "access failed due to a hardware error"},
    SdoAbortName{0x06070010,
                 "data type does not match, length of service parameter does not match"},
    SdoAbortName{0x06070012, "data type does not match, length of service parameter too high"},
    SdoAbortName{0x06070013, "data type does not match, length of service parameter too low"},
    SdoAbortName{0x06090011, "sub-index does not exist"},
    SdoAbortName{0x06090030, "value range of parameter exceeded"},
    SdoAbortName{0x06090031, "value of parameter written too high"},
    SdoAbortName{0x06090032, "value of parameter written too low"},
    SdoAbortName{0x06090036, "maximum value is less than minimum value"},
    SdoAbortName{0x060A0023, "resource not available: SDO connection"},
    SdoAbortName{0x08000000, "general error"},
    SdoAbortName{0x08000020, "data cannot be transferred or stored to the application"},
    SdoAbortName{0x08000021,
                 "data cannot be transferred or stored to the application because of local "
                 "control"},
    SdoAbortName{0x08000022,
                 "data cannot be transferred or stored to the application because of the present "
                 "device state"},
    SdoAbortName{0x08000023, "object dictionary not present or its dynamic generation failed"},
    SdoAbortName{0x08000024, "no data available"},
};

template <typename Table, typename Code>
constexpr bool sorted(const Table& table) {
  for (std::size_t i = 1; i < table.size(); ++i) {
    if (!(static_cast<Code>(table[i - 1].code) < static_cast<Code>(table[i].code))) {
      return false;
    }
  }
  return true;
}
static_assert(sorted<decltype(kEmcy), std::uint16_t>(kEmcy), "kEmcy must be sorted by code");
static_assert(sorted<decltype(kAbort), std::uint32_t>(kAbort), "kAbort must be sorted by code");

const EmcyName* find_emcy(std::uint16_t code) noexcept {
  const auto* it = std::lower_bound(kEmcy.begin(), kEmcy.end(), code,
                                    [](const EmcyName& e, std::uint16_t c) { return e.code < c; });
  return it != kEmcy.end() && it->code == code ? it : nullptr;
}

const SdoAbortName* find_abort(std::uint32_t code) noexcept {
  const auto* it =
      std::lower_bound(kAbort.begin(), kAbort.end(), code,
                       [](const SdoAbortName& e, std::uint32_t c) { return e.code < c; });
  return it != kAbort.end() && it->code == code ? it : nullptr;
}

}  // namespace

const char* emcy_name(std::uint16_t code) noexcept {
  if (code >= 0xFF00) {
    return "device specific";
  }
  // The code itself, then its classes: 0x2311 -> 0x2310 -> 0x2300 -> 0x2000.
  for (const std::uint16_t mask : {std::uint16_t{0xFFFF}, std::uint16_t{0xFFF0},
                                   std::uint16_t{0xFF00}, std::uint16_t{0xF000}}) {
    if (const EmcyName* e = find_emcy(static_cast<std::uint16_t>(code & mask))) {
      if (mask != 0xFFFF && e->code == 0x0000) {
        break;  // 0x0001..0x0FFF are not error codes: no "error reset" class
      }
      return e->name;
    }
  }
  return "unknown error code";
}

bool emcy_code_known(std::uint16_t code) noexcept {
  return find_emcy(code) != nullptr;
}

std::string describe_emcy(std::uint16_t code) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%04X (", static_cast<unsigned>(code));
  return std::string(buf) + emcy_name(code) + ")";
}

const char* sdo_abort_name(std::uint32_t code) noexcept {
  const SdoAbortName* a = find_abort(code);
  return a != nullptr ? a->name : "unknown abort code";
}

bool sdo_abort_known(std::uint32_t code) noexcept {
  return find_abort(code) != nullptr;
}

std::string describe_sdo_abort(std::uint32_t code) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%08X (", static_cast<unsigned>(code));
  return std::string(buf) + sdo_abort_name(code) + ")";
}

const char* error_register_bit_name(int bit) noexcept {
  switch (bit) {
    case 0:
      return "generic";
    case 1:
      return "current";
    case 2:
      return "voltage";
    case 3:
      return "temperature";
    case 4:
      return "communication";
    case 5:
      return "device profile";
    case 6:
      return "reserved";
    case 7:
      return "manufacturer";
    default:
      return "none";
  }
}

std::span<const EmcyName> emcy_table() noexcept {
  return kEmcy;
}

std::span<const SdoAbortName> sdo_abort_table() noexcept {
  return kAbort;
}

}  // namespace kr210::can_backend::names
