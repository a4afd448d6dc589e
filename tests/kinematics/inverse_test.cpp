// Inverse kinematics: round trips, reference vectors, singularities, unreachable and bad input.
#include "kinematics_test_math.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#if defined(__SANITIZE_ADDRESS__)
#define KR210_TEST_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define KR210_TEST_UNDER_ASAN 1
#endif
#endif

namespace kr210::kinematics {
namespace {

using test::random_in_limits;
using test::rotation_error;

inline double position_error(const Pose& a, const Pose& b) {
  return (a.translation() - b.translation()).norm();
}

/// Pose from a position and a quaternion given as x, y, z, w.
inline Pose pose_from(const Eigen::Vector3d& position, double qx, double qy, double qz, double qw) {
  Pose pose = Pose::Identity();
  pose.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
  pose.translation() = position;
  return pose;
}

#ifdef KR210_TEST_UNDER_ASAN
// The ASan build is also unoptimised (Debug), some hundred times slower: 100,000 round trips took
// 6 minutes there on a 2 GHz machine, 20,000 take about a minute. The full million runs in the
// default (optimised) build.
constexpr int kRoundTrips = 20'000;
constexpr int kOtherArmRoundTrips = 2'000;
constexpr int kCopyChecks = 1'000;
#else
constexpr int kRoundTrips = 1'000'000;
constexpr int kOtherArmRoundTrips = 20'000;
constexpr int kCopyChecks = 20'000;
#endif

// Distance of a configuration from the three singularities, in the units of the thresholds.
struct SingularityDistance {
  double wrist_rad;
  double elbow_rad;
  double shoulder_m;
};

SingularityDistance singularity_distance(const RobotModel& model, const JointVector& q) {
  const OpwParameters p = *opw_parameters(model);
  const double theta5 = q[4] + model.joints[4].theta_offset_rad;
  const double theta3 = q[2] + model.joints[2].theta_offset_rad;
  const double phi = std::atan2(p.c3_m, -p.a2_m);
  LinkFrames frames;
  forward_all(model, q, frames);
  const Eigen::Vector3d wc = frames.frames[5].translation();
  // Shoulder: the wrist centre's distance r from the arm plane through the base axis, r^2 =
  // x^2 + y^2 - b^2 (for b = 0, its distance from the axis).
  const double r2 = wc.head<2>().squaredNorm() - p.b_m * p.b_m;
  return {std::abs(std::sin(theta5)), std::abs(std::sin(theta3 + phi)),
          std::sqrt(std::max(r2, 0.0))};
}

// More than ten thresholds from every singularity: there the configuration itself must be among
// the solutions (closer, the IK snaps to the seed on purpose).
bool far_from_singularities(const RobotModel& model, const JointVector& q) {
  const SingularityDistance d = singularity_distance(model, q);
  return d.wrist_rad > 10.0 * model.wrist_singularity_rad &&
         d.elbow_rad > 10.0 * model.elbow_singularity_rad &&
         d.shoulder_m > 10.0 * model.shoulder_singularity_m;
}

TEST(Inverse, RoundTripOverRandomConfigurations) {
  const RobotModel model = kr210_defaults();
  std::mt19937_64 rng(20261212);
  IkResult result;
  int checked_membership = 0;
  double worst_position = 0.0;
  double worst_rotation = 0.0;
  double worst_joint = 0.0;
  int max_count = 0;
  for (int n = 0; n < kRoundTrips; ++n) {
    const JointVector q = random_in_limits(model, rng);
    const Pose target = forward(model, q);
    ASSERT_EQ(inverse(model, target, JointVector::Zero(), result), IkStatus::ok) << q.transpose();
    ASSERT_FALSE(result.truncated) << q.transpose();
    max_count = std::max(max_count, result.count);
    double nearest = std::numeric_limits<double>::infinity();
    for (int i = 0; i < result.count; ++i) {
      const IkSolution& s = result.solutions[static_cast<std::size_t>(i)];
      ASSERT_TRUE(s.q.allFinite());
      const Pose reached = forward(model, s.q);
      const double dp = position_error(reached, target);
      const double dr = rotation_error(reached.linear(), target.linear());
      if (s.singular) {
        // Snapping to the seed at a singularity moves the pose by at most the threshold.
        ASSERT_LT(dp, model.shoulder_singularity_m + model.tool.d_m * model.wrist_singularity_rad)
            << q.transpose();
        ASSERT_LT(dr, 2.0 * model.wrist_singularity_rad) << q.transpose();
      } else {
        ASSERT_LT(dp, 1e-9) << q.transpose() << " solution " << s.q.transpose();
        ASSERT_LT(dr, 1e-9) << q.transpose() << " solution " << s.q.transpose();
        worst_position = std::max(worst_position, dp);
        worst_rotation = std::max(worst_rotation, dr);
      }
      if (s.within_limits) {
        for (int j = 0; j < kNumJoints; ++j) {
          ASSERT_GE(s.q[j], model.limits.lower_rad[j]);
          ASSERT_LE(s.q[j], model.limits.upper_rad[j]);
        }
      }
      nearest = std::min(nearest, (s.q - q).cwiseAbs().maxCoeff());
    }
    if (far_from_singularities(model, q)) {
      ASSERT_LT(nearest, 1e-9) << "configuration not among the solutions: " << q.transpose();
      worst_joint = std::max(worst_joint, nearest);
      ++checked_membership;
    }
  }
  // Nearly every random configuration is far from the singularities.
  EXPECT_GT(checked_membership, kRoundTrips * 95 / 100);
  RecordProperty("worst_position_m", std::to_string(worst_position));
  RecordProperty("worst_rotation_rad", std::to_string(worst_rotation));
  RecordProperty("worst_joint_rad", std::to_string(worst_joint));
  RecordProperty("max_solutions", max_count);
}

// Another arm of the same (OPW) structure: a lateral offset b, offsets on joints 1, 3 and 6, a
// tool with its own rotation about z, other lengths. Paths the KR210 never takes (b != 0, the tool
// offset, theta1 from atan2(b, r)) are in the round trip too.
TEST(Inverse, RoundTripOnAnotherOrthoParallelArm) {
  RobotModel model = kr210_defaults();
  model.joints[0].theta_offset_rad = 0.2;
  model.joints[1].d_m = 0.12;  // b
  model.joints[1].a_m = 0.3;
  model.joints[2].a_m = 1.1;
  model.joints[2].theta_offset_rad = -0.1;
  model.joints[3].a_m = -0.2;
  model.joints[3].d_m = 1.2;
  model.joints[5].theta_offset_rad = 0.7;
  model.tool.theta_offset_rad = -0.4;
  model.tool.d_m = 0.25;
  ASSERT_TRUE(opw_parameters(model).has_value());
  std::mt19937_64 rng(7);
  IkResult result;
  int checked = 0;
  for (int n = 0; n < kOtherArmRoundTrips; ++n) {
    const JointVector q = random_in_limits(model, rng);
    const Pose target = forward(model, q);
    ASSERT_EQ(inverse(model, target, JointVector::Zero(), result), IkStatus::ok) << q.transpose();
    double nearest = std::numeric_limits<double>::infinity();
    for (int i = 0; i < result.count; ++i) {
      const IkSolution& s = result.solutions[static_cast<std::size_t>(i)];
      const Pose reached = forward(model, s.q);
      if (!s.singular) {
        ASSERT_LT(position_error(reached, target), 1e-9)
            << q.transpose() << " / " << s.q.transpose();
        ASSERT_LT(rotation_error(reached.linear(), target.linear()), 1e-9) << q.transpose();
      }
      nearest = std::min(nearest, (s.q - q).cwiseAbs().maxCoeff());
    }
    if (far_from_singularities(model, q)) {
      ASSERT_LT(nearest, 1e-9) << "configuration not among the solutions: " << q.transpose();
      ++checked;
    }
  }
  EXPECT_GT(checked, kOtherArmRoundTrips * 95 / 100);
}

// kr210.md "Test vectors" (IK_debug.py of the seed project): q recorded rounded to 0.01 rad.
struct Vector {
  Eigen::Vector3d ee;
  double qx, qy, qz, qw;
  Eigen::Vector3d wc;
  JointVector q;
};

TEST(Inverse, SeedProjectTestVectors) {
  const RobotModel model = kr210_defaults();
  const Vector vectors[] = {
      {{2.16135, -1.42635, 1.55109},
       0.708611,
       0.186356,
       -0.157931,
       0.661967,
       {1.89451, -1.44302, 1.69366},
       (JointVector() << -0.65, 0.45, -0.36, 0.95, 0.79, 0.49).finished()},
      {{-0.56754, 0.93663, 3.0038},
       0.62073,
       0.48318,
       0.38759,
       0.480629,
       {-0.638, 0.64198, 2.9988},
       (JointVector() << -0.79, -0.11, -2.33, 1.94, 1.14, -3.68).finished()},
      {{-1.3863, 0.02074, 0.90986},
       0.01735,
       -0.2179,
       0.9025,
       0.371016,
       {-1.1669, -0.17989, 0.85137},
       (JointVector() << -2.99, -0.12, 0.94, 4.06, 1.29, -4.12).finished()},
  };
  IkResult result;
  for (const Vector& v : vectors) {
    const Pose target = pose_from(v.ee, v.qx, v.qy, v.qz, v.qw);
    ASSERT_EQ(inverse(model, target, JointVector::Zero(), result), IkStatus::ok);
    double nearest = std::numeric_limits<double>::infinity();
    for (int i = 0; i < result.count; ++i) {
      const IkSolution& s = result.solutions[static_cast<std::size_t>(i)];
      nearest = std::min(nearest, (s.q - v.q).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(nearest, 0.005) << "recorded q " << v.q.transpose();
    // The wrist centre of the recorded pose, 0.303 m behind the gripper along its x axis.
    LinkFrames frames;
    forward_all(model, result.solutions[0].q, frames);
    EXPECT_LT((frames.frames[5].translation() - v.wc).norm(), 1e-4);
  }
}

TEST(Inverse, WristSingularityKeepsTheSeedsQ4) {
  const RobotModel model = kr210_defaults();
  const JointVector q = (JointVector() << 0.3, 0.2, -0.4, 1.1, 0.0, -0.6).finished();
  const Pose target = forward(model, q);
  const JointVector seed = (JointVector() << 0.3, 0.2, -0.4, 0.7, 0.0, 0.0).finished();
  IkResult result;
  ASSERT_EQ(inverse(model, target, seed, result), IkStatus::ok);
  bool found = false;
  for (int i = 0; i < result.count; ++i) {
    const IkSolution& s = result.solutions[static_cast<std::size_t>(i)];
    if ((s.q.head<3>() - q.head<3>()).cwiseAbs().maxCoeff() < 1e-9) {
      EXPECT_TRUE(s.singular);
      EXPECT_EQ(s.q[4], 0.0);
      const Pose reached = forward(model, s.q);
      EXPECT_LT(position_error(reached, target), 1e-9);
      EXPECT_LT(rotation_error(reached.linear(), target.linear()), 1e-9);
      if (std::abs(s.q[3] - seed[3]) < 1e-12) {
        found = true;
        // The whole rotation about the aligned axes went to q6: q4 + q6 is preserved.
        EXPECT_NEAR(std::remainder(s.q[3] + s.q[5] - (q[3] + q[5]), 2.0 * kPi), 0.0, 1e-9);
      }
    }
  }
  EXPECT_TRUE(found) << "no solution keeps q4 at the seed's " << seed[3];
  const std::optional<int> best = select_nearest(model, result, seed);
  ASSERT_TRUE(best.has_value());
  EXPECT_NEAR(result.solutions[static_cast<std::size_t>(*best)].q[3], seed[3], 1e-12);
}

TEST(Inverse, ShoulderSingularityKeepsTheSeedsQ1) {
  const RobotModel model = kr210_defaults();
  // Wrist centre on the base axis, gripper pointing straight up.
  Pose target = Pose::Identity();
  target.linear() = rotation_from_rpy(0.0, -kPi / 2.0, 0.0);
  target.translation() = Eigen::Vector3d(0.0, 0.0, 2.2 + model.tool.d_m);
  const JointVector seed = (JointVector() << 0.8, 0.0, 0.0, 0.0, 0.5, 0.0).finished();
  IkResult result;
  ASSERT_EQ(inverse(model, target, seed, result), IkStatus::ok);
  ASSERT_GT(result.count, 0);
  bool found = false;
  for (int i = 0; i < result.count; ++i) {
    const IkSolution& s = result.solutions[static_cast<std::size_t>(i)];
    EXPECT_TRUE(s.singular);
    const Pose reached = forward(model, s.q);
    EXPECT_LT(position_error(reached, target), 1e-9) << s.q.transpose();
    EXPECT_LT(rotation_error(reached.linear(), target.linear()), 1e-9) << s.q.transpose();
    found = found || std::abs(s.q[0] - seed[0]) < 1e-12;
  }
  EXPECT_TRUE(found);
}

TEST(Inverse, StretchedElbowIsSolvedAndFlagged) {
  const RobotModel model = kr210_defaults();
  const OpwParameters p = *opw_parameters(model);
  const double stretched_q3 = -std::atan2(p.c3_m, -p.a2_m) - model.joints[2].theta_offset_rad +
                              2.0 * kPi;  // elbow angle 0, wrapped into the q3 range
  JointVector q =
      (JointVector() << 0.4, 0.3, std::remainder(stretched_q3, 2.0 * kPi), 0.2, 0.5, 0.1)
          .finished();
  const Pose target = forward(model, q);
  IkResult result;
  ASSERT_EQ(inverse(model, target, JointVector::Zero(), result), IkStatus::ok);
  bool found = false;
  for (int i = 0; i < result.count; ++i) {
    const IkSolution& s = result.solutions[static_cast<std::size_t>(i)];
    const Pose reached = forward(model, s.q);
    EXPECT_LT(position_error(reached, target), 1e-9);
    if ((s.q - q).cwiseAbs().maxCoeff() < 1e-6) {
      found = true;
      EXPECT_TRUE(s.singular);
    }
  }
  EXPECT_TRUE(found);
}

// Joint-2 axis centre of the front shoulder for base angle theta1, and the reach of the arm from
// it, both from the model.
struct Shoulder {
  Eigen::Vector3d centre;
  double outer_m;
};

Shoulder front_shoulder(const RobotModel& model, double theta1) {
  const OpwParameters p = *opw_parameters(model);
  return {{p.a1_m * std::cos(theta1), p.a1_m * std::sin(theta1), p.c1_m},
          p.c2_m + std::hypot(p.a2_m, p.c3_m)};
}

Pose pose_with_wrist_centre(const RobotModel& model, const Eigen::Vector3d& wc,
                            const Eigen::Matrix3d& rotation) {
  // The gripper sits c4 ahead of the wrist centre along its own x axis (URDF convention).
  Pose target = Pose::Identity();
  target.linear() = rotation;
  target.translation() = wc + rotation.col(0) * model.tool.d_m;
  return target;
}

TEST(Inverse, BeyondTheWorkspaceIsUnreachable) {
  const RobotModel model = kr210_defaults();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  std::uniform_real_distribution<double> elevation(-kPi / 2.0 + 0.05, kPi / 2.0 - 0.05);
  std::uniform_real_distribution<double> beyond(1e-6, 3.0);
  IkResult result;
  for (int n = 0; n < 100'000; ++n) {
    const double theta1 = angle(rng);
    const double el = elevation(rng);
    const Shoulder s = front_shoulder(model, theta1);
    const Eigen::Vector3d dir(std::cos(el) * std::cos(theta1), std::cos(el) * std::sin(theta1),
                              std::sin(el));
    const Eigen::Vector3d wc = s.centre + dir * (s.outer_m + beyond(rng));
    const Pose target = pose_with_wrist_centre(
        model, wc, rotation_from_rpy(angle(rng), elevation(rng), angle(rng)));
    result.count = 5;
    ASSERT_EQ(inverse(model, target, JointVector::Zero(), result), IkStatus::unreachable)
        << wc.transpose();
    ASSERT_EQ(result.count, 0);
  }
}

TEST(Inverse, OnTheBoundaryIsSolvedAndJustBeyondIsUnreachable) {
  const RobotModel model = kr210_defaults();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  std::uniform_real_distribution<double> elevation(-kPi / 2.0 + 0.05, kPi / 2.0 - 0.05);
  IkResult result;
  for (int n = 0; n < 10'000; ++n) {
    const double theta1 = angle(rng);
    const double el = elevation(rng);
    const Shoulder s = front_shoulder(model, theta1);
    const Eigen::Vector3d dir(std::cos(el) * std::cos(theta1), std::cos(el) * std::sin(theta1),
                              std::sin(el));
    const Eigen::Matrix3d rotation = rotation_from_rpy(angle(rng), elevation(rng), angle(rng));
    const Pose on = pose_with_wrist_centre(model, s.centre + dir * s.outer_m, rotation);
    ASSERT_EQ(inverse(model, on, JointVector::Zero(), result), IkStatus::ok);
    for (int i = 0; i < result.count; ++i) {
      const IkSolution& sol = result.solutions[static_cast<std::size_t>(i)];
      ASSERT_TRUE(sol.singular);
      ASSERT_LT(position_error(forward(model, sol.q), on), 1e-6);
    }
    const Pose beyond =
        pose_with_wrist_centre(model, s.centre + dir * (s.outer_m + 1e-9), rotation);
    ASSERT_EQ(inverse(model, beyond, JointVector::Zero(), result), IkStatus::unreachable);
    ASSERT_EQ(result.count, 0);
  }
}

TEST(Inverse, InvalidInputGivesNoSolutionAndNoNan) {
  const RobotModel model = kr210_defaults();
  const Pose good = forward(model, (JointVector() << 0.1, 0.2, 0.3, 0.4, 0.5, 0.6).finished());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<Pose> bad;
  Pose p = good;
  p.translation().x() = nan;
  bad.push_back(p);
  p = good;
  p.translation().z() = inf;
  bad.push_back(p);
  p = good;
  p.linear()(1, 2) = nan;
  bad.push_back(p);
  p = good;
  p.linear() *= 1.01;  // scaled
  bad.push_back(p);
  p = good;
  p.linear()(0, 1) += 0.1;  // sheared
  bad.push_back(p);
  p = good;
  p.linear().col(0) *= -1.0;  // a reflection
  bad.push_back(p);
  IkResult result;
  for (const Pose& target : bad) {
    result.count = 3;
    EXPECT_EQ(inverse(model, target, JointVector::Zero(), result), IkStatus::invalid_input);
    EXPECT_EQ(result.status, IkStatus::invalid_input);
    EXPECT_EQ(result.count, 0);
    EXPECT_FALSE(select_nearest(model, result, JointVector::Zero()).has_value());
  }
  JointVector seed = JointVector::Zero();
  seed[2] = nan;
  EXPECT_EQ(inverse(model, good, seed, result), IkStatus::invalid_input);
  EXPECT_EQ(result.count, 0);
  // A DH table that is not of the KR210's structure is refused, not solved wrongly.
  RobotModel bent = model;
  bent.joints[4].a_m = 0.1;
  EXPECT_EQ(inverse(bent, good, JointVector::Zero(), result), IkStatus::invalid_input);
  EXPECT_EQ(result.count, 0);
}

// The solver works from its own copy of what it needs: a model changed (or gone) after it was
// set up does not change its answers, and one set up from a model the closed form cannot solve
// refuses every target.
TEST(Inverse, SolverKeepsItsModelAndRefusesAnUnsolvableOne) {
  RobotModel model = kr210_defaults();
  const JointVector q = (JointVector() << 0.5, 0.3, -0.2, 0.8, -0.6, 1.2).finished();
  const Pose target = forward(model, q);
  const InverseKinematics solver(model);
  ASSERT_TRUE(solver.solvable());
  IkResult before;
  ASSERT_EQ(solver.solve(target, q, before), IkStatus::ok);
  model.joints[2].a_m = 2.0;
  model.limits.upper_rad.setZero();
  IkResult after;
  ASSERT_EQ(solver.solve(target, q, after), IkStatus::ok);
  ASSERT_EQ(after.count, before.count);
  for (int i = 0; i < before.count; ++i) {
    const auto k = static_cast<std::size_t>(i);
    EXPECT_EQ(after.solutions[k].q, before.solutions[k].q);
    EXPECT_EQ(after.solutions[k].within_limits, before.solutions[k].within_limits);
  }

  RobotModel bent = kr210_defaults();
  bent.joints[4].a_m = 0.1;
  const InverseKinematics refused(bent);
  EXPECT_FALSE(refused.solvable());
  IkResult result;
  result.count = 5;
  EXPECT_EQ(refused.solve(target, q, result), IkStatus::invalid_input);
  EXPECT_EQ(result.count, 0);
}

// Every in-limit 2pi copy is there: for each solution within limits, replacing any one joint by
// its value +-2pi that is also within limits gives another returned solution. And no solution
// within limits appears twice.
TEST(Inverse, EveryInLimitTwoPiCopyIsReturnedOnce) {
  const RobotModel model = kr210_defaults();
  const InverseKinematics solver(model);
  std::mt19937_64 rng(31);
  IkResult result;
  constexpr double kTwoPi = 2.0 * kPi;
  const auto find = [&result](const JointVector& q) {
    int found = 0;
    for (int i = 0; i < result.count; ++i) {
      const IkSolution& s = result.solutions[static_cast<std::size_t>(i)];
      found += s.within_limits && (s.q - q).cwiseAbs().maxCoeff() < 1e-9 ? 1 : 0;
    }
    return found;
  };
  int copies = 0;
  for (int n = 0; n < kCopyChecks; ++n) {
    // Near +-180 deg on joint 1 half of the time, where its copy is within limits too.
    JointVector q = random_in_limits(model, rng);
    if (n % 2 == 0) {
      q[0] = std::uniform_real_distribution<double>(-1.0, 1.0)(rng) > 0.0 ? 3.1 : -3.1;
    }
    ASSERT_EQ(solver.solve(forward(model, q), JointVector::Zero(), result), IkStatus::ok);
    ASSERT_FALSE(result.truncated);
    for (int i = 0; i < result.count; ++i) {
      const IkSolution& s = result.solutions[static_cast<std::size_t>(i)];
      if (!s.within_limits) {
        continue;
      }
      ASSERT_EQ(find(s.q), 1) << "solution " << s.q.transpose() << " of " << q.transpose();
      for (int j = 0; j < kNumJoints; ++j) {
        for (const double turn : {-kTwoPi, kTwoPi}) {
          JointVector copy = s.q;
          copy[j] += turn;
          if (copy[j] >= model.limits.lower_rad[j] && copy[j] <= model.limits.upper_rad[j]) {
            ASSERT_EQ(find(copy), 1)
                << "copy of joint " << j + 1 << " missing: " << s.q.transpose();
            ++copies;
          }
        }
      }
    }
  }
  // Joints 4 and 6 (+-350 deg) have a copy for most values, joint 1 near +-180 deg.
  EXPECT_GT(copies, kCopyChecks);
}

TEST(Inverse, SelectNearestPicksTheWeightedNearestWithinLimits) {
  RobotModel model = kr210_defaults();
  const JointVector q = (JointVector() << 0.5, 0.3, -0.2, 0.8, -0.6, 1.2).finished();
  IkResult result;
  ASSERT_EQ(inverse(model, forward(model, q), q, result), IkStatus::ok);
  const std::optional<int> best = select_nearest(model, result, q);
  ASSERT_TRUE(best.has_value());
  EXPECT_LT((result.solutions[static_cast<std::size_t>(*best)].q - q).cwiseAbs().maxCoeff(), 1e-9);
  // Brute force over the candidates with other weights agrees with the selection.
  model.selection_weights << 5.0, 4.0, 3.0, 0.1, 0.1, 0.1;
  const JointVector seed = (JointVector() << 0.0, 0.0, 0.0, 3.0, 0.0, -3.0).finished();
  const std::optional<int> weighted = select_nearest(model, result, seed);
  ASSERT_TRUE(weighted.has_value());
  double best_cost = std::numeric_limits<double>::infinity();
  int best_index = -1;
  for (int i = 0; i < result.count; ++i) {
    const IkSolution& s = result.solutions[static_cast<std::size_t>(i)];
    const double cost = ((s.q - seed).array().square() * model.selection_weights.array()).sum();
    if (s.within_limits && cost < best_cost) {
      best_cost = cost;
      best_index = i;
    }
  }
  EXPECT_EQ(*weighted, best_index);
  // Out-of-limit candidates are never selected.
  for (auto& s : result.solutions) {
    s.within_limits = false;
  }
  EXPECT_FALSE(select_nearest(model, result, seed).has_value());
}

}  // namespace
}  // namespace kr210::kinematics
