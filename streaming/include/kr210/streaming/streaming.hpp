#pragma once
/// kr210::streaming, the front door of the real-time plane: one configured UDP peer streams a
/// joint or Cartesian target every cycle (like KUKA RSI or ABB EGM) and gets the measured state
/// back. Depends on kr210::control, kinematics and motion.
///
/// - datagram.hpp:    the binary layout, version 1 (little-endian, fixed size, magic, version,
///                    size field, sequence number, CRC-32), pure encode/decode (any thread).
/// - udp_plane.hpp:   UdpPlane, the socket and its receiver thread: peer filter, drop counters,
///                    state replies; feeds the loop through a lock-free SPSC ring.
/// - stream_hook.hpp: StreamHook, the control::CycleHook on the loop: newest target, IK nearest
///                    the current joints, online jerk-limited tracking (tracker.hpp), and the
///                    fault stream_timeout when the stream stops for timeout_cycles.
///
/// Use (set-up thread):
///
///   streaming::StreamHook hook(robot.model, stream_config);
///   controller.set_cycle_hook(&hook);             // before the loop starts
///   streaming::UdpPlane plane(hook, {listen, peer});
///   plane.start();  ...  controller.start_realtime();  ...  plane.stop();
///
/// The loop side allocates nothing, takes no lock and makes no system call.

#include "kr210/streaming/datagram.hpp"
#include "kr210/streaming/stream_hook.hpp"
#include "kr210/streaming/tracker.hpp"
#include "kr210/streaming/udp_plane.hpp"
