#pragma once
// The real-time plane of `kr210ctl serve` (kr210::streaming): the --rt-* options, and the
// StreamHook + UdpPlane pair that lives as long as serve runs (the hook goes into every
// Controller the server enables; the socket answers also while disabled).
#include "kr210/config/robot.hpp"
#include "kr210/streaming/streaming.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <memory>
#include <string>

namespace kr210::cli {

struct RealtimeOptions {
  std::string listen;  ///< ADDR:PORT; empty: no real-time plane
  std::string peer;    ///< ADDR[:PORT], required with listen
  int timeout_cycles = 20;
  double speed = 100.0;  ///< percent of the joint limits the tracker may use
};

void add_realtime_options(CLI::App& app, RealtimeOptions& options);

class RealtimePlane {
 public:
  /// Validates the options (UsageError naming the option) and binds the socket
  /// (std::runtime_error naming the address). Starts the receiver thread.
  RealtimePlane(const config::RobotConfig& robot, const RealtimeOptions& options);
  RealtimePlane(const RealtimePlane&) = delete;
  RealtimePlane& operator=(const RealtimePlane&) = delete;
  ~RealtimePlane();

  [[nodiscard]] streaming::StreamHook& hook() noexcept { return *hook_; }
  /// The "realtime" object of serve's status.
  [[nodiscard]] nlohmann::json status_json() const;

 private:
  std::unique_ptr<streaming::StreamHook> hook_;
  std::unique_ptr<streaming::UdpPlane> plane_;
};

}  // namespace kr210::cli
