// KUKA's axis convention against the model: docs/rsi.md "KUKA's axis convention" names the facts.
#include "kr210/rsi_backend/axes.hpp"
#include "kr210/config/rsi.hpp"
#include "kr210/config/yaml_reader.hpp"
#include "kr210/kinematics/kinematics.hpp"
#include "shipped_config.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <numbers>

namespace kr210::rsi {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

const config::RsiConfig& shipped_rsi() {
  static const auto c = config::load_rsi_config(config::default_rsi_config_path());
  return c;
}

TEST(RsiAxes, ShippedFileEqualsTheDefaults) {
  const config::RsiConfig defaults;
  const config::RsiConfig& c = shipped_rsi();
  EXPECT_EQ(c.axes.sign, defaults.axes.sign);
  EXPECT_EQ(c.axes.offset_deg, defaults.axes.offset_deg);
  EXPECT_EQ(c.listen_port, defaults.listen_port);
  EXPECT_EQ(c.sentype, defaults.sentype);
  EXPECT_EQ(c.cycle_ms, defaults.cycle_ms);
  EXPECT_EQ(c.axiscorr_lower_deg, defaults.axiscorr_lower_deg);
  EXPECT_EQ(c.axiscorr_upper_deg, defaults.axiscorr_upper_deg);
  EXPECT_DOUBLE_EQ(c.silence_timeout_s, defaults.silence_timeout_s);
}

TEST(RsiAxes, KukaHomeIsTheUprightArmWithTheForearmLevel) {
  // KUKA HOME {0, -90, 90, 0, 0, 0}: link arm vertical, arm horizontal pointing forward, wrist
  // straight: the model's q = 0, whose gripper_link is at (2.153, 0, 1.946) m.
  const Axes home{0, -90, 90, 0, 0, 0};
  const hal::JointVector q = kuka_to_joints(shipped_rsi().axes, home);
  for (int j = 0; j < 6; ++j) {
    EXPECT_NEAR(q[j], 0.0, 1e-12) << "joint " << j + 1;
  }
  const auto& model = testing::shipped::robot().model;
  const kinematics::Pose pose = kinematics::forward(model, q);
  EXPECT_NEAR(pose.translation().x(), 2.153, 1e-9);
  EXPECT_NEAR(pose.translation().y(), 0.0, 1e-9);
  EXPECT_NEAR(pose.translation().z(), 1.946, 1e-9);
}

TEST(RsiAxes, MappedDatasheetRangesAgreeWithTheJointLimits) {
  // KUKA's axis ranges of the KR 210 family (docs/rsi.md): A1 +-185, A2 -140..-5, A3 -120..155,
  // A4 +-350, A5 +-125, A6 +-350 deg.
  const Axes lower{-185, -140, -120, -350, -125, -350};
  const Axes upper{185, -5, 155, 350, 125, 350};
  const auto& map = shipped_rsi().axes;
  const hal::JointVector a = kuka_to_joints(map, lower);
  const hal::JointVector b = kuka_to_joints(map, upper);
  const auto& limits = testing::shipped::robot().model.limits;
  for (int j = 0; j < 6; ++j) {
    const double lo = std::min(a[j], b[j]) * kRadToDeg;
    const double hi = std::max(a[j], b[j]) * kRadToDeg;
    const double cfg_lo = limits.lower_rad[j] * kRadToDeg;
    const double cfg_hi = limits.upper_rad[j] * kRadToDeg;
    // The model's range lies within KUKA's, and every bound agrees but the lower one of joint_2:
    // the URDF stops it at -45 deg, 5 deg before KUKA's A2 = -5 deg (docs/rsi.md).
    EXPECT_LE(lo, cfg_lo + 1e-9) << "joint " << j + 1;
    EXPECT_GE(hi, cfg_hi - 1e-9) << "joint " << j + 1;
    EXPECT_NEAR(hi, cfg_hi, 1e-9) << "joint " << j + 1;
    EXPECT_NEAR(lo, cfg_lo, j == 1 ? 5.0 + 1e-9 : 1e-9) << "joint " << j + 1;
  }
}

TEST(RsiAxes, ASignFlipWouldBreakTheRangesOfA2AndA3) {
  // The test above can fail: flipping A3's sign maps -120..155 to -245..30, not -210..65.
  config::KukaAxisMap flipped = shipped_rsi().axes;
  flipped.sign[2] = -flipped.sign[2];
  const hal::JointVector q = kuka_to_joints(flipped, Axes{0, -90, 155, 0, 0, 0});
  EXPECT_GT(std::abs(q[2] * kRadToDeg - 65.0), 1.0);
}

TEST(RsiAxes, RoundTripAndDeltas) {
  const auto& map = shipped_rsi().axes;
  const Axes a{12.5, -100.0, 110.0, -33.0, 44.0, -270.0};
  const Axes back = joints_to_kuka(map, kuka_to_joints(map, a));
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_NEAR(back[i], a[i], 1e-9);
  }
  const hal::JointVector d = kuka_delta_to_joints(map, Axes{1, 1, 1, 1, 1, 1});
  EXPECT_NEAR(d[0], -1.0 / kRadToDeg, 1e-12);  // A1 turns the other way than joint_1
  EXPECT_NEAR(d[1], 1.0 / kRadToDeg, 1e-12);
}

TEST(RsiConfig, RefusesBadValuesNamingTheKey) {
  const std::string good = R"(listen: {address: 127.0.0.1, port: 49152}
sentype: KR210CTL
cycle_ms: 4
ak_reference: aspos
axiscorr: {lower_deg: [-9, -9, -9, -9, -9, -9], upper_deg: [9, 9, 9, 9, 9, 9]}
missed_cycle: {policy: fault, max_consecutive: 3}
silence_timeout_s: 0.03
first_packet_timeout_s: 5
kuka_axes: {sign: [-1, 1, 1, -1, 1, -1], offset_deg: [0, 90, -90, 0, 0, 0]}
)";
  const config::RsiConfig c = config::parse_rsi_config(good, "good.yaml");
  EXPECT_EQ(c.missed_cycle, config::RsiMissedCycle::fault);
  EXPECT_EQ(c.max_missed_consecutive, 3);
  auto bad = [&](const std::string& from, const std::string& to) {
    std::string text = good;
    text.replace(text.find(from), from.size(), to);
    try {
      (void)config::parse_rsi_config(text, "bad.yaml");
    } catch (const config::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(bad("cycle_ms: 4", "cycle_ms: 5").find("cycle_ms"), std::string::npos);
  EXPECT_NE(bad("sign: [-1,", "sign: [0,").find("sign"), std::string::npos);
  EXPECT_NE(bad("sentype: KR210CTL", "sentype: \"a b\"").find("sentype"), std::string::npos);
  EXPECT_NE(bad("lower_deg: [-9,", "lower_deg: [9,").find("lower_deg"), std::string::npos);
  EXPECT_NE(bad("policy: fault", "policy: maybe").find("policy"), std::string::npos);
}

}  // namespace
}  // namespace kr210::rsi
