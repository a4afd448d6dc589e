#pragma once
// Shared by the tests of tests/motion: a joint vector written out in one call.
#include "kr210/kinematics/kinematics.hpp"

namespace kr210::motion::test {

inline kinematics::JointVector joints(double q1, double q2, double q3, double q4, double q5,
                                      double q6) {
  kinematics::JointVector q;
  q << q1, q2, q3, q4, q5, q6;
  return q;
}

}  // namespace kr210::motion::test
