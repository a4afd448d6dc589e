// kr210ctl busload [--can-config FILE] [--rate HZ] [--bitrate BPS] [--fd-data-bitrate BPS]
//                  [--json]: the CAN bus load of the cyclic drive traffic of a can.yaml.
//
// --can-config is the drive bus file, as in run and pick-place; --config is its old name here
// (deprecated, with a warning: everywhere else --config is the robot file).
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
#include "cli_util.hpp"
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
  std::string deprecated_config;  // --config, the old name of --can-config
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

int run_busload(BusloadOptions opt) {
  if (!opt.deprecated_config.empty()) {
    std::fprintf(stderr,
                 "kr210ctl busload: warning: --config is deprecated here (elsewhere it is the "
                 "robot file); use --can-config %s\n",
                 opt.deprecated_config.c_str());
    opt.config = opt.deprecated_config;
  }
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
    Json frame_list = Json::array();
    for (const auto& f : frames) {
      frame_list.push_back({{"name", f.name},
                            {"payload_bytes", f.payload},
                            {"count", f.count},
                            {"bits_each", bits_each(f, timing)}});
    }
    print_json(Json{{"config", opt.config},
                    {"fd", cfg.fd},
                    {"rate_hz", cfg.rate_hz},
                    {"nominal_bitrate", cfg.bitrate},
                    {"data_bitrate", cfg.fd ? cfg.fd_data_bitrate : 0},
                    {"frames", std::move(frame_list)},
                    {"frames_per_cycle", r.frames_per_cycle},
                    {"bits_per_cycle", r.bits_per_cycle},
                    {"nominal_bits_per_cycle", r.nominal_bits_per_cycle},
                    {"data_bits_per_cycle", r.data_bits_per_cycle},
                    {"bus_time_per_cycle_us", r.bus_time_per_cycle_s * 1e6},
                    {"cycle_period_us", r.cycle_period_s * 1e6},
                    {"load_percent", r.load * 100.0},
                    {"load_no_stuffing_percent", best.load * 100.0},
                    {"warning", r.warning},
                    {"fits", r.fits}});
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
      auto* can_config =
          app.add_option("--can-config", opt->config, "drive bus file")->capture_default_str();
      app.add_option("--config", opt->deprecated_config,
                     "deprecated old name of --can-config (elsewhere --config is the robot file)")
          ->excludes(can_config);
      app.add_option("--rate", opt->rate_hz, "cycle rate [Hz] (default: rate_hz of the config)")
          ->check(real_in(1.0, 100000.0, "Hz"));
      app.add_option("--bitrate", opt->bitrate, "nominal bit rate [bit/s] (default: the config)")
          ->check(integer_in(10'000, 1'000'000, "bit/s"));
      app.add_option("--fd-data-bitrate", opt->fd_data_bitrate,
                     "CAN FD data-phase bit rate [bit/s]; implies CAN FD")
          ->check(integer_in(10'000, 8'000'000, "bit/s"));
      app.add_flag("--json", opt->json,
                   "one JSON object: config, fd, rate_hz, nominal_bitrate, data_bitrate [bit/s], "
                   "frames [{name, payload_bytes, count, bits_each}], frames_per_cycle, "
                   "bits_per_cycle, nominal_bits_per_cycle, data_bits_per_cycle, "
                   "bus_time_per_cycle_us, cycle_period_us, load_percent, "
                   "load_no_stuffing_percent, warning, fits");
      return [opt] { return run_busload(*opt); };
    }};

}  // namespace
}  // namespace kr210::cli
