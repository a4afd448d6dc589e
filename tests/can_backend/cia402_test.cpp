// CiA 402: statusword decoding, drive-side transitions, the master-side state machine.
#include "kr210/can_backend/cia402.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "alloc_guard.hpp"

using namespace kr210::can_backend::cia402;
using namespace std::chrono_literals;

TEST(Cia402, DecodesEveryStateOfTheReferenceTable) {
  EXPECT_EQ(decode_statusword(0x0000), State::not_ready_to_switch_on);
  EXPECT_EQ(decode_statusword(0x0040), State::switch_on_disabled);
  EXPECT_EQ(decode_statusword(0x0021), State::ready_to_switch_on);
  EXPECT_EQ(decode_statusword(0x0023), State::switched_on);
  EXPECT_EQ(decode_statusword(0x0027), State::operation_enabled);
  EXPECT_EQ(decode_statusword(0x0007), State::quick_stop_active);
  EXPECT_EQ(decode_statusword(0x000F), State::fault_reaction_active);
  EXPECT_EQ(decode_statusword(0x0008), State::fault);
  // Bits outside the masks do not matter: voltage enabled, warning, remote, target reached.
  EXPECT_EQ(decode_statusword(0x0237), State::operation_enabled);   // candump TPDO1 example
  EXPECT_EQ(decode_statusword(0x0660), State::switch_on_disabled);  // bit 5 is outside 0x4F
  EXPECT_EQ(decode_statusword(0x0028), State::fault);
  EXPECT_EQ(decode_statusword(0x0031), State::ready_to_switch_on);
  EXPECT_EQ(decode_statusword(0x0001), State::unknown);
  EXPECT_EQ(decode_statusword(0x0041), State::unknown);
}

TEST(Cia402, EncodeStateRoundTrips) {
  for (State s : {State::not_ready_to_switch_on, State::switch_on_disabled,
                  State::ready_to_switch_on, State::switched_on, State::operation_enabled,
                  State::quick_stop_active, State::fault_reaction_active, State::fault}) {
    EXPECT_EQ(decode_statusword(encode_state(s)), s) << to_string(s);
  }
  EXPECT_EQ(decode_statusword(encode_state(State::unknown)), State::unknown);
}

TEST(Cia402, DriveSideEnableSequence) {
  State s = State::switch_on_disabled;
  s = drive_transition(s, cw::kEnableOperation, 0);  // no shortcut from SOD
  EXPECT_EQ(s, State::switch_on_disabled);
  s = drive_transition(s, cw::kShutdown, 0);
  EXPECT_EQ(s, State::ready_to_switch_on);
  s = drive_transition(s, cw::kSwitchOn, cw::kShutdown);
  EXPECT_EQ(s, State::switched_on);
  s = drive_transition(s, cw::kEnableOperation, cw::kSwitchOn);
  EXPECT_EQ(s, State::operation_enabled);
  EXPECT_EQ(drive_transition(s, cw::kSwitchOn, 0), State::switched_on);               // T5
  EXPECT_EQ(drive_transition(s, cw::kShutdown, 0), State::ready_to_switch_on);        // T8
  EXPECT_EQ(drive_transition(s, cw::kDisableVoltage, 0), State::switch_on_disabled);  // T9
  s = drive_transition(s, cw::kQuickStop, cw::kEnableOperation);
  EXPECT_EQ(s, State::quick_stop_active);                                             // T11
  EXPECT_EQ(drive_transition(s, cw::kEnableOperation, 0), State::operation_enabled);  // T16
  EXPECT_EQ(drive_transition(s, cw::kDisableVoltage, 0), State::switch_on_disabled);  // T12
  EXPECT_EQ(drive_transition(State::switched_on, cw::kQuickStop, 0), State::switch_on_disabled);
  EXPECT_EQ(drive_transition(State::ready_to_switch_on, cw::kQuickStop, 0),
            State::switch_on_disabled);
}

TEST(Cia402, FaultResetActsOnTheRisingEdgeOnly) {
  EXPECT_EQ(drive_transition(State::fault, cw::kFaultReset, cw::kFaultReset), State::fault);
  EXPECT_EQ(drive_transition(State::fault, cw::kDisableVoltage, 0), State::fault);
  EXPECT_EQ(drive_transition(State::fault, cw::kEnableOperation, 0), State::fault);
  EXPECT_EQ(drive_transition(State::fault, cw::kFaultReset, 0), State::switch_on_disabled);
  EXPECT_EQ(drive_transition(State::fault, cw::kFaultReset | cw::kShutdown, cw::kShutdown),
            State::switch_on_disabled);
}

namespace {
// A minimal drive for the master tests: applies the controlword with the drive-side table.
struct FakeDrive {
  State state = State::switch_on_disabled;
  std::uint16_t prev = 0;
  bool frozen = false;
  void apply(std::uint16_t c) {
    if (!frozen) {
      state = drive_transition(state, c, prev);
    }
    prev = c;
  }
  std::uint16_t sw() const { return encode_state(state); }
};
}  // namespace

TEST(Cia402, MasterBringsDriveToOperationEnabledInThreeSteps) {
  DriveStateMachine sm(1s);
  FakeDrive drive;
  sm.request(Target::enabled, 0ms);
  std::vector<std::uint16_t> sent;
  DriveStateMachine::Step step;
  for (int cycle = 0; cycle < 10; ++cycle) {
    step = sm.update(drive.sw(), cycle * 4ms);
    sent.push_back(step.controlword);
    if (step.progress == Progress::reached) {
      break;
    }
    drive.apply(step.controlword);
  }
  ASSERT_EQ(step.progress, Progress::reached);
  EXPECT_EQ(drive.state, State::operation_enabled);
  const std::vector<std::uint16_t> expected{cw::kShutdown, cw::kSwitchOn, cw::kEnableOperation,
                                            cw::kEnableOperation};
  EXPECT_EQ(sent, expected);
}

TEST(Cia402, MasterQuickStopAndDisable) {
  DriveStateMachine sm(1s);
  FakeDrive drive;
  drive.state = State::operation_enabled;
  sm.request(Target::quick_stop, 0ms);
  auto step = sm.update(drive.sw(), 0ms);
  EXPECT_EQ(step.controlword, cw::kQuickStop);
  EXPECT_EQ(step.progress, Progress::in_progress);
  drive.apply(step.controlword);
  step = sm.update(drive.sw(), 4ms);
  EXPECT_EQ(step.progress, Progress::reached);
  EXPECT_EQ(step.state, State::quick_stop_active);

  sm.request(Target::disabled, 8ms);
  step = sm.update(drive.sw(), 8ms);
  EXPECT_EQ(step.controlword, cw::kDisableVoltage);
  drive.apply(step.controlword);
  step = sm.update(drive.sw(), 12ms);
  EXPECT_EQ(step.progress, Progress::reached);
  EXPECT_EQ(drive.state, State::switch_on_disabled);
}

TEST(Cia402, MasterFaultResetMakesAnEdgeThenReEnables) {
  DriveStateMachine sm(1s);
  FakeDrive drive;
  drive.state = State::fault;
  drive.prev = cw::kFaultReset;  // bit 7 left high by someone before us
  sm.request(Target::enabled, 0ms);
  auto step = sm.update(drive.sw(), 0ms);
  EXPECT_EQ(step.progress, Progress::fault);  // enabling never resets a fault by itself
  EXPECT_EQ(step.controlword & cw::kFaultResetBit, 0);
  drive.apply(step.controlword);  // bit 7 now low at the drive

  sm.request(Target::fault_reset, 4ms);
  step = sm.update(drive.sw(), 4ms);
  drive.apply(step.controlword);
  EXPECT_EQ(drive.state, State::switch_on_disabled);  // 0 was sent before, now the 0 -> 1 edge
  EXPECT_EQ(step.controlword, cw::kFaultReset);
  step = sm.update(drive.sw(), 8ms);
  EXPECT_EQ(step.progress, Progress::reached);

  // With bit 7 high in the previous command, the master must send 0 first.
  FakeDrive d2;
  d2.state = State::fault;
  DriveStateMachine sm2(1s);
  sm2.request(Target::fault_reset, 0ms);
  (void)sm2.update(d2.sw(), 0ms);  // sends 0x80
  d2.state = State::fault;         // the drive faults again at once
  sm2.request(Target::fault_reset, 4ms);
  step = sm2.update(d2.sw(), 4ms);
  EXPECT_EQ(step.controlword, cw::kDisableVoltage);
  step = sm2.update(d2.sw(), 8ms);
  EXPECT_EQ(step.controlword, cw::kFaultReset);
}

TEST(Cia402, MasterReportsTheStateItIsStuckIn) {
  DriveStateMachine sm(100ms);
  FakeDrive drive;
  sm.request(Target::enabled, 0ms);
  auto step = sm.update(drive.sw(), 0ms);
  drive.apply(step.controlword);  // -> ready to switch on
  drive.frozen = true;            // the drive never switches on
  for (auto t = 4ms; t <= 100ms; t += 4ms) {
    step = sm.update(drive.sw(), t);
    ASSERT_EQ(step.progress, Progress::in_progress) << t.count();
  }
  step = sm.update(drive.sw(), 108ms);
  EXPECT_EQ(step.progress, Progress::timed_out);
  EXPECT_EQ(sm.stuck_state(), State::ready_to_switch_on);
  EXPECT_EQ(step.controlword, cw::kSwitchOn);  // keeps asking
  drive.frozen = false;
  drive.apply(step.controlword);
  step = sm.update(drive.sw(), 112ms);
  EXPECT_EQ(step.progress, Progress::in_progress);  // moving again: the timer restarted
}

TEST(Cia402, MasterUpdateDoesNotAllocate) {
  DriveStateMachine sm(1s);
  FakeDrive drive;
  sm.request(Target::enabled, 0ms);
  kr210::testing::AllocGuard guard;
  for (int i = 0; i < 100; ++i) {
    auto step = sm.update(drive.sw(), i * 1ms);
    drive.apply(step.controlword);
  }
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_EQ(drive.state, State::operation_enabled);
}
