// kr210ctl busload: the CAN bus load of the cyclic drive traffic of a can.yaml.
//
// Output keys of --json (one object):
//   config                  path of the can.yaml read
//   fd                      true when CAN FD frames (with bit-rate switch) were assumed
//   rate_hz                 cycle rate
//   nominal_bitrate         arbitration bit rate [bit/s]
//   data_bitrate            FD data-phase bit rate [bit/s], 0 for classical CAN
//   frames                  [{name, payload_bytes, count, bits_each}] of one cycle
//   frames_per_cycle        number of frames in one cycle
//   bits_per_cycle          nominal + data-phase bits, worst-case stuffing
//   nominal_bits_per_cycle  bits at the nominal rate
//   data_bits_per_cycle     bits at the data rate (0 classical)
//   bus_time_per_cycle_us   time the cycle occupies the bus
//   cycle_period_us         1e6 / rate_hz
//   load_percent            100 * bus time / period
//   load_no_stuffing_percent  the same without any stuff bits (best case)
//   warning                 load above 70 %: little room for SDO, EMCY and heartbeat
//   fits                    load at most 100 %
// Exit status: 0 when the cycle fits, 1 when it does not, 2 on a bad argument or config.
#include "command.hpp"
#include "kr210/can_backend/busload.hpp"
#include "kr210/config/can.hpp"

#include <cstdio>
#include <memory>
#include <string>

namespace kr210::cli {
namespace {

struct BusloadOptions {
  std::string config = config::default_can_config_path();
  double rate_hz = 0.0;
  std::int64_t bitrate = 0;
  std::int64_t fd_data_bitrate = 0;
  bool json = false;
};

std::uint32_t bits_each(const can_backend::CycleFrame& f, const can_backend::BusTiming& t) {
  if (t.fd()) {
    const auto b = can_backend::fd_frame_bits(f.payload, true, can_backend::Stuffing::worst_case);
    return b.nominal + b.data;
  }
  return can_backend::classical_frame_bits(f.payload, can_backend::Stuffing::worst_case);
}

int run_busload(const BusloadOptions& opt) {
  config::CanConfig cfg = config::load_can_config(opt.config);
  if (opt.rate_hz > 0.0) {
    cfg.rate_hz = opt.rate_hz;
  }
  if (opt.bitrate > 0) {
    cfg.bitrate = opt.bitrate;
  }
  if (opt.fd_data_bitrate > 0) {
    if (opt.fd_data_bitrate < cfg.bitrate) {
      throw UsageError("--fd-data-bitrate " + std::to_string(opt.fd_data_bitrate) +
                       " is below the nominal bit rate " + std::to_string(cfg.bitrate));
    }
    cfg.fd = true;
    cfg.fd_data_bitrate = opt.fd_data_bitrate;
  }
  const auto frames = can_backend::cycle_frames(cfg);
  const can_backend::BusTiming timing = can_backend::bus_timing(cfg);
  const can_backend::BusloadResult r = can_backend::busload(frames, cfg.rate_hz, timing);
  const can_backend::BusloadResult best =
      can_backend::busload(frames, cfg.rate_hz, timing, can_backend::Stuffing::none);

  if (opt.json) {
    std::printf("{\"config\": \"%s\", \"fd\": %s, \"rate_hz\": %.6g, \"nominal_bitrate\": %lld, ",
                opt.config.c_str(), cfg.fd ? "true" : "false", cfg.rate_hz,
                static_cast<long long>(cfg.bitrate));
    std::printf("\"data_bitrate\": %lld, \"frames\": [",
                static_cast<long long>(cfg.fd ? cfg.fd_data_bitrate : 0));
    for (std::size_t i = 0; i < frames.size(); ++i) {
      std::printf("%s{\"name\": \"%s\", \"payload_bytes\": %zu, \"count\": %d, \"bits_each\": %u}",
                  i == 0 ? "" : ", ", frames[i].name.c_str(), frames[i].payload, frames[i].count,
                  bits_each(frames[i], timing));
    }
    std::printf(
        "], \"frames_per_cycle\": %d, \"bits_per_cycle\": %llu, \"nominal_bits_per_cycle\": %llu, "
        "\"data_bits_per_cycle\": %llu, \"bus_time_per_cycle_us\": %.3f, \"cycle_period_us\": "
        "%.3f, \"load_percent\": %.2f, \"load_no_stuffing_percent\": %.2f, \"warning\": %s, "
        "\"fits\": %s}\n",
        r.frames_per_cycle, static_cast<unsigned long long>(r.bits_per_cycle),
        static_cast<unsigned long long>(r.nominal_bits_per_cycle),
        static_cast<unsigned long long>(r.data_bits_per_cycle), r.bus_time_per_cycle_s * 1e6,
        r.cycle_period_s * 1e6, r.load * 100.0, best.load * 100.0, r.warning ? "true" : "false",
        r.fits ? "true" : "false");
    return r.fits ? kExitOk : kExitFailure;
  }

  if (cfg.fd) {
    std::printf("bus:              CAN FD %lld / %lld bit/s (nominal / data), %.6g Hz cycle\n",
                static_cast<long long>(cfg.bitrate), static_cast<long long>(cfg.fd_data_bitrate),
                cfg.rate_hz);
  } else {
    std::printf("bus:              classical CAN %lld bit/s, %.6g Hz cycle\n",
                static_cast<long long>(cfg.bitrate), cfg.rate_hz);
  }
  std::printf("frames per cycle: %d (", r.frames_per_cycle);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    std::printf("%s%d x %s %zu B = %u bits", i == 0 ? "" : ", ", frames[i].count,
                frames[i].name.c_str(), frames[i].payload, bits_each(frames[i], timing));
  }
  std::printf(")\n");
  if (cfg.fd) {
    std::printf("bits per cycle:   %llu (%llu nominal + %llu data), worst-case stuffing\n",
                static_cast<unsigned long long>(r.bits_per_cycle),
                static_cast<unsigned long long>(r.nominal_bits_per_cycle),
                static_cast<unsigned long long>(r.data_bits_per_cycle));
  } else {
    std::printf("bits per cycle:   %llu, worst-case stuffing (%llu without stuffing)\n",
                static_cast<unsigned long long>(r.bits_per_cycle),
                static_cast<unsigned long long>(best.bits_per_cycle));
  }
  std::printf("bus time:         %.1f us of a %.1f us cycle\n", r.bus_time_per_cycle_s * 1e6,
              r.cycle_period_s * 1e6);
  std::printf("load:             %.1f %% (%.1f %% without stuffing)\n", r.load * 100.0,
              best.load * 100.0);
  if (!r.fits) {
    std::printf(
        "does not fit: the cycle needs %.1f %% of the bus. Lower the rate, shorten the PDOs, %s"
        "split the drives over two buses.\n",
        r.load * 100.0, cfg.fd ? "raise the data bit rate or " : "use CAN FD or ");
    return kExitFailure;
  }
  if (r.warning) {
    std::printf(
        "warning: load above %.0f %%: little headroom for SDO, EMCY and heartbeat traffic.\n",
        can_backend::kBusloadWarning * 100.0);
  }
  return kExitOk;
}

const Registrar cmd_busload_registrar{
    "busload", "CAN bus load of the cyclic drive traffic (SYNC + RPDOs + TPDOs) of a can.yaml",
    [](CLI::App& app) -> Runner {
      auto opt = std::make_shared<BusloadOptions>();
      app.add_option("--config", opt->config, "drive bus configuration")->capture_default_str();
      app.add_option("--rate", opt->rate_hz, "cycle rate [Hz] (default: rate_hz of the config)")
          ->check(CLI::Range(1.0, 100000.0));
      app.add_option("--bitrate", opt->bitrate, "nominal bit rate [bit/s] (default: the config)")
          ->check(CLI::Range(std::int64_t{10'000}, std::int64_t{1'000'000}));
      app.add_option("--fd-data-bitrate", opt->fd_data_bitrate,
                     "CAN FD data-phase bit rate [bit/s]; implies CAN FD")
          ->check(CLI::Range(std::int64_t{10'000}, std::int64_t{8'000'000}));
      app.add_flag("--json", opt->json, "one JSON object (keys documented in cmd_busload.cpp)");
      return [opt] { return run_busload(*opt); };
    }};

}  // namespace
}  // namespace kr210::cli
