#pragma once
/// kr210::rsi, the front door of the RSI backend (a KUKA KR C4 over RobotSensorInterface):
/// - protocol.hpp: the <Rob>/<Sen> packets, sans I/O (bounded, validating, allocation free);
/// - axes.hpp: KUKA's axis angles A1..A6 <-> the model's joints (config/rsi.yaml kuka_axes);
/// - rsi_hardware.hpp: RsiHardware, the hal::HardwareInterface that the KRC clocks;
/// - krc_emulator.hpp: an emulated KR C4 (kr210-krc) for tests and benchmarks.
/// Facts, sources and the KRC side: docs/rsi.md.

#include "kr210/rsi_backend/axes.hpp"
#include "kr210/rsi_backend/krc_emulator.hpp"
#include "kr210/rsi_backend/protocol.hpp"
#include "kr210/rsi_backend/rsi_hardware.hpp"
