// Joint-space planning with OMPL: RRTConnect plus PathSimplifier, seeded per plan.
#include "kr210/planning/planning.hpp"

#include <ompl/base/MotionValidator.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>
#include <stdexcept>

namespace kr210::planning {

namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {

constexpr int kJoints = kinematics::kNumJoints;

/// OMPL's global seed, set once before any of its generators exists (else it warns and ignores
/// it). Every generator that plan() uses is then re-seeded locally, so this only pins down
/// generators OMPL might create behind our back.
void seed_ompl_once() {
  static std::once_flag flag;
  std::call_once(flag, [] {
    ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
    ompl::RNG::setSeed(1);
  });
}

JointVector to_vector(const ob::State* state) {
  const auto* s = state->as<ob::RealVectorStateSpace::StateType>();
  JointVector q;
  for (int i = 0; i < kJoints; ++i) {
    q[i] = s->values[i];
  }
  return q;
}

void from_vector(const JointVector& q, ob::State* state) {
  auto* s = state->as<ob::RealVectorStateSpace::StateType>();
  for (int i = 0; i < kJoints; ++i) {
    s->values[i] = q[i];
  }
}

/// The uniform sampler of the joint box with a generator seeded by the plan, not by OMPL's
/// global sequence (which depends on how many generators exist already).
class SeededSampler final : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint32_t seed)
      : ob::RealVectorStateSampler(space) {
    rng_.setLocalSeed(seed);
  }
};

class SeededRrtConnect final : public og::RRTConnect {
 public:
  SeededRrtConnect(const ob::SpaceInformationPtr& si, std::uint32_t seed) : og::RRTConnect(si) {
    rng_.setLocalSeed(seed);
  }
};

class SeededSimplifier final : public og::PathSimplifier {
 public:
  SeededSimplifier(const ob::SpaceInformationPtr& si, std::uint32_t seed) : og::PathSimplifier(si) {
    rng_.setLocalSeed(seed);
  }
};

/// Checks an edge at a fixed max-norm joint step (OMPL's default resolution is a fraction of the
/// whole space's L2 extent, 0.2 rad here: far too coarse at 2.5 m from the base).
class StepMotionValidator final : public ob::MotionValidator {
 public:
  StepMotionValidator(const ob::SpaceInformationPtr& si, const JointPlanner& planner,
                      const StateValidity& valid, std::int64_t& checks)
      : ob::MotionValidator(si), planner_(planner), validity_(valid), checks_(checks) {}

  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const bool ok = planner_.line_free(to_vector(s1), to_vector(s2), validity_, &checks_);
    ok ? ++valid_ : ++invalid_;
    return ok;
  }

  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    const JointVector a = to_vector(s1);
    const JointVector b = to_vector(s2);
    const double span = (b - a).cwiseAbs().maxCoeff();
    const int steps =
        std::max(1, static_cast<int>(std::ceil(span / planner_.options().edge_step_rad)));
    double last = 0.0;
    for (int k = 1; k <= steps; ++k) {
      const double u = static_cast<double>(k) / steps;
      ++checks_;
      if (!validity_(a + u * (b - a))) {
        if (last_valid.first != nullptr) {
          from_vector(a + last * (b - a), last_valid.first);
        }
        last_valid.second = last;
        ++invalid_;
        return false;
      }
      last = u;
    }
    ++valid_;
    return true;
  }

 private:
  const JointPlanner& planner_;
  const StateValidity& validity_;
  std::int64_t& checks_;
};

bool within(const JointVector& q, const JointVector& lo, const JointVector& hi) {
  return q.allFinite() && (q.array() >= lo.array()).all() && (q.array() <= hi.array()).all();
}

}  // namespace

const char* to_string(PathStatus status) noexcept {
  switch (status) {
    case PathStatus::ok:
      return "ok";
    case PathStatus::invalid_input:
      return "invalid_input";
    case PathStatus::start_invalid:
      return "start_invalid";
    case PathStatus::goal_invalid:
      return "goal_invalid";
    case PathStatus::not_found:
      return "not_found";
  }
  return "unknown";
}

/// OMPL's objects for one planner. Rebuilt per plan (the validity callback and the seeds change);
/// the space and its bounds are kept.
struct JointPlanner::Ompl {
  std::shared_ptr<ob::RealVectorStateSpace> space;
};

JointPlanner::JointPlanner(const JointLimits& limits, const PlannerOptions& options)
    : options_(options), ompl_(std::make_unique<Ompl>()) {
  seed_ompl_once();
  const bool custom = (options.upper_rad.array() > options.lower_rad.array()).all();
  lower_rad_ = custom ? options.lower_rad.cwiseMax(limits.lower_rad) : limits.lower_rad;
  upper_rad_ = custom ? options.upper_rad.cwiseMin(limits.upper_rad) : limits.upper_rad;
  if (!(lower_rad_.allFinite() && upper_rad_.allFinite() &&
        (upper_rad_.array() > lower_rad_.array()).all())) {
    throw std::invalid_argument("planning: the joint bounds are empty or not finite");
  }
  if (!(options.edge_step_rad > 0.0 && options.range_rad > 0.0 && options.max_iterations > 0 &&
        options.seed != 0)) {
    throw std::invalid_argument(
        "planning: edge_step_rad and range_rad must be > 0, max_iterations > 0, seed != 0");
  }
  ompl_->space = std::make_shared<ob::RealVectorStateSpace>(kJoints);
  ob::RealVectorBounds bounds(kJoints);
  for (int i = 0; i < kJoints; ++i) {
    bounds.setLow(static_cast<unsigned>(i), lower_rad_[i]);
    bounds.setHigh(static_cast<unsigned>(i), upper_rad_[i]);
  }
  ompl_->space->setBounds(bounds);
  const std::uint32_t seed = options.seed;
  ompl_->space->setStateSamplerAllocator(
      [seed](const ob::StateSpace* space) { return std::make_shared<SeededSampler>(space, seed); });
}

JointPlanner::~JointPlanner() = default;
JointPlanner::JointPlanner(JointPlanner&&) noexcept = default;
JointPlanner& JointPlanner::operator=(JointPlanner&&) noexcept = default;

bool JointPlanner::line_free(const JointVector& a, const JointVector& b, const StateValidity& valid,
                             std::int64_t* checks) const {
  const double span = (b - a).cwiseAbs().maxCoeff();
  const int steps = std::max(1, static_cast<int>(std::ceil(span / options_.edge_step_rad)));
  for (int k = 0; k <= steps; ++k) {
    if (checks != nullptr) {
      ++*checks;
    }
    if (!valid(a + (static_cast<double>(k) / steps) * (b - a))) {
      return false;
    }
  }
  return true;
}

JointPath JointPlanner::plan(const JointVector& start, const JointVector& goal,
                             const StateValidity& valid) {
  const auto began = std::chrono::steady_clock::now();
  JointPath path;
  auto finish = [&](PathStatus status) {
    path.status = status;
    path.planning_time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
    return path;
  };
  if (!within(start, lower_rad_, upper_rad_) || !within(goal, lower_rad_, upper_rad_)) {
    return finish(PathStatus::invalid_input);
  }
  ++path.validity_checks;
  if (!valid(start)) {
    return finish(PathStatus::start_invalid);
  }
  ++path.validity_checks;
  if (!valid(goal)) {
    return finish(PathStatus::goal_invalid);
  }
  if (line_free(start, goal, valid, &path.validity_checks)) {
    path.direct = true;
    path.waypoints = {start, goal};
    return finish(PathStatus::ok);
  }

  auto si = std::make_shared<ob::SpaceInformation>(ompl_->space);
  si->setStateValidityChecker([&valid, &path](const ob::State* state) {
    ++path.validity_checks;
    return valid(to_vector(state));
  });
  si->setMotionValidator(
      std::make_shared<StepMotionValidator>(si, *this, valid, path.validity_checks));
  si->setup();

  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  ob::ScopedState<> s(ompl_->space);
  ob::ScopedState<> g(ompl_->space);
  from_vector(start, s.get());
  from_vector(goal, g.get());
  pdef->setStartAndGoalStates(s, g);

  auto planner = std::make_shared<SeededRrtConnect>(si, options_.seed);
  planner->setRange(options_.range_rad);
  planner->setProblemDefinition(pdef);
  planner->setup();
  // Counting calls of the condition counts RRTConnect's iterations (it asks once per loop).
  int calls = 0;
  const int limit = options_.max_iterations;
  const ob::PlannerTerminationCondition ptc([&calls, limit] { return ++calls > limit; });
  const ob::PlannerStatus solved = planner->solve(ptc);
  path.iterations = std::min(calls, limit);
  if (solved != ob::PlannerStatus::EXACT_SOLUTION) {
    return finish(PathStatus::not_found);
  }
  auto* geometric = pdef->getSolutionPath()->as<og::PathGeometric>();
  if (options_.simplify) {
    // Not simplifyMax: it ends with a B-spline smoothing that turns the path into a hundred
    // vertices, and every vertex becomes a PTP of the time parameterisation.
    SeededSimplifier simplifier(si, options_.seed);
    simplifier.reduceVertices(*geometric);
    simplifier.collapseCloseVertices(*geometric);
    for (int pass = 0; pass < 5 && simplifier.shortcutPath(*geometric); ++pass) {
    }
    simplifier.reduceVertices(*geometric);
  }
  path.waypoints.clear();
  for (std::size_t i = 0; i < geometric->getStateCount(); ++i) {
    path.waypoints.push_back(to_vector(geometric->getState(i)));
  }
  // The simplifier keeps the ends; make them bit-exact.
  path.waypoints.front() = start;
  path.waypoints.back() = goal;
  return finish(PathStatus::ok);
}

}  // namespace kr210::planning
