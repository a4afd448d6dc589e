#pragma once
/// kr210::kinematics, the front door: forward and inverse kinematics of the KR210.
///
/// Poses are gripper_link in base_link in the URDF convention (the DH-to-URDF rotation applied).
/// Every function here is noexcept, allocates nothing and may be called from any thread,
/// including the real-time control thread.

#include "kr210/kinematics/model.hpp"

#include <optional>

namespace kr210::kinematics {

/// One DH transform, the only place the DH formula is written.
[[nodiscard]] Pose dh_transform(const DhRow& row, double q_rad) noexcept;

/// Gripper pose (gripper_link in base_link, URDF convention).
[[nodiscard]] Pose forward(const RobotModel& model, const JointVector& q) noexcept;

/// Frames of links 1..6 (DH frames, base_link coordinates) and, last, the gripper (URDF).
struct LinkFrames {
  std::array<Pose, kNumJoints + 1> frames;
};
void forward_all(const RobotModel& model, const JointVector& q, LinkFrames& out) noexcept;

enum class IkStatus { ok, unreachable, invalid_input };

struct IkSolution {
  JointVector q = JointVector::Zero();
  bool within_limits = false;
  bool singular = false;
};

/// Up to 8 geometric branches times the +-2pi copies of q4 and q6 that fall within limits, times
/// the +-2pi copy of q1: the KR210's joint 1 spans +-185 deg, so within 5 deg of +-180 deg both
/// q1 and q1 -+ 2pi are in limits (8 x 2 x 2 x 2 = 64; seen: 48). Without that copy a robot at
/// q1 = 182 deg would be sent the long way round to -178 deg.
inline constexpr int kMaxIkSolutions = 64;

struct IkResult {
  IkStatus status = IkStatus::invalid_input;
  int count = 0;  ///< valid entries in solutions
  std::array<IkSolution, kMaxIkSolutions> solutions{};
  /// More candidates existed than fit in `solutions`: impossible with limits where at most three
  /// joints span more than 2 pi (the KR210: joints 1, 4, 6); the last ones enumerated are dropped.
  bool truncated = false;
};

/// The inverse kinematics of one robot, with everything `inverse` derives from the model (the OPW
/// parameters, the rotation from the target to frame 6, the limits) worked out once: a
/// controller that solves every cycle pays for the solve only. It keeps copies, not a reference
/// to the model. solve() is const, noexcept and allocates nothing; one solver may serve several
/// threads.
class InverseKinematics {
 public:
  explicit InverseKinematics(const RobotModel& model) noexcept;

  /// False when the model is not an arm the closed form solves (see opw_parameters); solve()
  /// then returns invalid_input.
  [[nodiscard]] bool solvable() const noexcept { return solvable_; }

  /// The solutions of `target`, as `inverse` below describes them.
  [[nodiscard]] IkStatus solve(const Pose& target, const JointVector& seed,
                               IkResult& out) const noexcept;

 private:
  bool solvable_ = false;
  OpwParameters opw_{};
  /// R06 = R_target * target_to_frame6_: undoes the DH-to-URDF rotation and the tool's rotation.
  Eigen::Matrix3d target_to_frame6_ = Eigen::Matrix3d::Identity();
  JointVector theta_offset_rad_ = JointVector::Zero();
  JointVector lower_rad_ = JointVector::Zero();
  JointVector upper_rad_ = JointVector::Zero();
  double forearm_m_ = 0.0;  ///< |(a2, c3)|, joint 3 to the wrist centre
  double phi_rad_ = 0.0;    ///< angle of the forearm against the DH x axis of frame 3
  double wrist_singularity_rad_ = 0.0;
  double shoulder_singularity_m_ = 0.0;
  double elbow_singularity_rad_ = 0.0;
};

/// Every candidate solution of `target` (closed form, wrist-centre decoupling): shoulder front and
/// back, elbow up and down, wrist and flipped wrist (q4 + pi, -q5, q6 + pi), each with every
/// combination of in-limit +-2pi copies of its joints (within_limits = true), or, if some joint
/// has no in-limit copy, once with values wrapped to [-pi, pi] and within_limits = false.
///
/// Singularities, on purpose (`seed`, the current joints, resolves the free joint):
/// - wrist, |q5| < wrist_singularity_rad: q5 is set to 0, q4 keeps the seed's value and q6 takes
///   the whole rotation about the aligned axes (one solution per arm branch instead of two). The
///   pose then differs from the target by at most that angle (gripper: c4 times it).
/// - shoulder, wrist centre within shoulder_singularity_m of the joint_1 axis: q1 keeps the seed's
///   value (and the seed's + pi for the back shoulder); the wrist centre is projected into that
///   arm plane (an error of at most the threshold), unless that leaves the reach, then the exact
///   q1 is used.
/// - elbow, within elbow_singularity_rad of stretched or folded (the workspace boundary): still
///   solved; a target exactly on the boundary gives one elbow solution.
/// Every solution touched by one of these has singular = true.
///
/// Status: ok (count > 0, possibly none within limits), unreachable (wrist centre out of reach),
/// invalid_input (non-finite target or seed, a rotation that is not orthonormal and right-handed
/// to 1e-6, or a model the closed form cannot solve: see opw_parameters). Never writes NaN: the
/// last two give count 0.
///
/// Each call sets up an InverseKinematics for `model` first; code that solves for one model many
/// times keeps one instead.
[[nodiscard]] IkStatus inverse(const RobotModel& model, const Pose& target, const JointVector& seed,
                               IkResult& out) noexcept;

/// Index of the within-limits solution nearest `seed` (weighted joint distance), if any.
[[nodiscard]] std::optional<int> select_nearest(const RobotModel& model, const IkResult& result,
                                                const JointVector& seed) noexcept;

/// Geometric Jacobian at the gripper point in base_link: rows 0-2 linear, 3-5 angular.
using Jacobian = Eigen::Matrix<double, 6, kNumJoints>;
[[nodiscard]] Jacobian jacobian(const RobotModel& model, const JointVector& q) noexcept;

/// Yoshikawa manipulability sqrt(det(J J^T)).
[[nodiscard]] double manipulability(const RobotModel& model, const JointVector& q) noexcept;

/// R = Rz(yaw) * Ry(pitch) * Rx(roll), the URDF fixed-axis roll-pitch-yaw [rad]. Angles that are
/// exact multiples of pi/2 give exact 0 and +-1 entries.
[[nodiscard]] Eigen::Matrix3d rotation_from_rpy(double roll_rad, double pitch_rad,
                                                double yaw_rad) noexcept;
/// (roll, pitch, yaw) [rad] of a rotation, pitch in [-pi/2, pi/2], roll and yaw in (-pi, pi]; at
/// pitch = +-pi/2 (gimbal lock) roll is 0 and yaw takes the whole rotation about z.
[[nodiscard]] Eigen::Vector3d rpy_from_rotation(const Eigen::Matrix3d& rotation) noexcept;

}  // namespace kr210::kinematics
