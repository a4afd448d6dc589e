#include "serve_realtime.hpp"

#include "command.hpp"
#include "numbers.hpp"

#include <spdlog/spdlog.h>

#include <stdexcept>

namespace kr210::cli {

void add_realtime_options(CLI::App& app, RealtimeOptions& o) {
  auto* listen = app.add_option("--rt-listen", o.listen,
                                "real-time plane: UDP ADDR:PORT for streamed targets (port 0: a "
                                "free port, see status .realtime.listen)");
  app.add_option("--rt-peer", o.peer,
                 "real-time plane: the one sender accepted, ADDR[:PORT] (no port: any port)")
      ->needs(listen);
  app.add_option("--rt-timeout-cycles", o.timeout_cycles,
                 "real-time plane: loop cycles without a target that stop the stream (fault "
                 "stream_timeout)")
      ->check(integer_in(1, 100000))
      ->capture_default_str();
  app.add_option("--rt-speed", o.speed,
                 "real-time plane: percent of the joint limits the tracking may use")
      ->check(speed_percent())
      ->capture_default_str();
}

RealtimePlane::RealtimePlane(const config::RobotConfig& robot, const RealtimeOptions& o) {
  if (o.peer.empty()) {
    throw UsageError(
        "--rt-listen needs --rt-peer ADDR[:PORT]: the real-time plane accepts one "
        "configured peer");
  }
  streaming::PlaneConfig plane;
  streaming::StreamConfig stream;
  try {
    plane.listen = streaming::parse_endpoint(o.listen, true, "--rt-listen");
    plane.peer = streaming::parse_endpoint(o.peer, false, "--rt-peer");
    stream.timeout_cycles = o.timeout_cycles;
    stream.speed_fraction = o.speed / 100.0;
    streaming::validate(stream);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  hook_ = std::make_unique<streaming::StreamHook>(robot.model, stream);
  plane_ = std::make_unique<streaming::UdpPlane>(*hook_, plane);
  plane_->start();
  spdlog::info("serve: real-time plane on udp {}:{}, peer {}, stream timeout {} cycles",
               plane.listen.host, plane_->port(), plane.peer.text(), stream.timeout_cycles);
}

RealtimePlane::~RealtimePlane() {
  if (plane_) {
    plane_->stop();
  }
}

nlohmann::json RealtimePlane::status_json() const {
  const streaming::PlaneStatus s = plane_->status();
  const streaming::PlaneCounters& c = s.counters;
  return nlohmann::json{{"listen", s.listen},
                        {"peer", s.peer},
                        {"mode", streaming::to_string(s.loop.mode)},
                        {"received", c.received},
                        {"dropped", c.dropped},
                        {"late", c.late},
                        {"dropped_foreign", c.dropped_foreign},
                        {"dropped_oversized", c.dropped_oversized},
                        {"dropped_malformed", c.dropped_malformed},
                        {"ring_full", c.ring_full},
                        {"queries", c.queries},
                        {"replies", c.replies},
                        {"taken", s.loop.taken},
                        {"rejected", s.loop.rejected},
                        {"timeouts", s.loop.timeouts},
                        {"streams", s.loop.streams},
                        {"last_sequence", s.loop.last_sequence},
                        {"timeout_cycles", s.stream.timeout_cycles},
                        {"speed", 100.0 * s.stream.speed_fraction}};
}

}  // namespace kr210::cli
