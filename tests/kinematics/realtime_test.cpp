// FK, IK, selection and the Jacobian allocate nothing (they run on the control thread).
#include "alloc_guard.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <gtest/gtest.h>

#include <type_traits>

namespace kr210::kinematics {
namespace {

static_assert(noexcept(forward(std::declval<const RobotModel&>(),
                               std::declval<const JointVector&>())));
static_assert(noexcept(forward_all(std::declval<const RobotModel&>(),
                                   std::declval<const JointVector&>(),
                                   std::declval<LinkFrames&>())));
static_assert(noexcept(inverse(std::declval<const RobotModel&>(), std::declval<const Pose&>(),
                               std::declval<const JointVector&>(), std::declval<IkResult&>())));
static_assert(noexcept(std::declval<const InverseKinematics&>().solve(
    std::declval<const Pose&>(), std::declval<const JointVector&>(), std::declval<IkResult&>())));
static_assert(noexcept(InverseKinematics(std::declval<const RobotModel&>())));
static_assert(noexcept(select_nearest(std::declval<const RobotModel&>(),
                                      std::declval<const IkResult&>(),
                                      std::declval<const JointVector&>())));
static_assert(noexcept(jacobian(std::declval<const RobotModel&>(),
                                std::declval<const JointVector&>())));

TEST(KinematicsRealtime, NothingAllocates) {
  const RobotModel model = kr210_defaults();
  IkResult result;
  LinkFrames frames;
  const InverseKinematics solver(model);
  const JointVector q = (JointVector() << 0.3, 0.2, -0.4, 1.1, 0.7, -0.6).finished();
  Pose unreachable = Pose::Identity();
  unreachable.translation() << 9.0, 0.0, 0.0;
  int found = 0;
  double sink = 0.0;
  {
    testing::AllocGuard guard;
    for (int n = 0; n < 100; ++n) {
      const Pose pose = forward(model, q);
      forward_all(model, q, frames);
      if (inverse(model, pose, q, result) == IkStatus::ok) {
        found += select_nearest(model, result, q).has_value() ? 1 : 0;
      }
      (void)inverse(model, unreachable, q, result);
      if (solver.solve(pose, q, result) == IkStatus::ok) {
        found += select_nearest(model, result, q).has_value() ? 1 : 0;
      }
      sink += jacobian(model, q)(0, 0) + manipulability(model, q);
    }
    EXPECT_EQ(guard.allocations(), 0u);
  }
  EXPECT_EQ(found, 200);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace kr210::kinematics
