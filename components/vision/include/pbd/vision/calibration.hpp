// pbd::vision — camera-to-base calibration from a marker on the arm (no DDS).
//
// A sphere marker of known radius sits at a known offset from the flange (marker_offset: the TCP of a tool
// that ends in the ball). At each of several robot poses the marker's centre is found in the depth image
// (SphereDetector: camera frame) and computed by forward kinematics (base frame). The camera-to-base rigid
// transform x_base = R x_camera + p is the least-squares fit over these point pairs, in closed form
// (Kabsch: SVD of the cross-covariance, with the reflection fix). Observations whose residual exceeds
// outlier_threshold are dropped one at a time (the worst first) while enough remain, and reported.
//
// Degenerate pose sets are refused with CalibrationError naming what is wrong: fewer than min_poses
// detected markers, marker positions (nearly) collinear (their spread across the best-fit line below
// min_spread), or a non-finite value in an observation (index named).
//
// The residual (RMS and max of |R c_i + p - b_i| over the used observations, metres) is what the safety
// monitor adds to its sensor uncertainty (`calibration_residual`, the max is written: conservative).
#pragma once

#include <pbd/vision/sphere_detector.hpp>

#include <stdexcept>
#include <string>
#include <vector>

namespace pbd::vision {

/// A calibration that cannot be solved (too few poses, collinear markers, ...). The message says why.
struct CalibrationError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct RigidFit {
  ur::Transform transform{};       ///< x_to = R x_from + p
  double rms = 0;                  ///< RMS residual [m]
  double max = 0;                  ///< largest residual [m]
  std::vector<double> residuals;   ///< per pair [m]
};

/// The least-squares rigid transform mapping `from` onto `to` (same length, pairs by index). Throws
/// CalibrationError for fewer than 3 pairs, unequal lengths, non-finite values (index named) or collinear
/// points (spread across their line below min_spread [m]).
RigidFit fit_rigid(const std::vector<Vec3>& from, const std::vector<Vec3>& to, double min_spread = 0.02);

/// The RMS distance of points from their best-fit line [m] (0 for fewer than 2 points).
double spread_across_line(const std::vector<Vec3>& points);

struct CalibrationConfig {
  ur::Model model = ur::Model::UR10;
  ur::Vec6 marker_offset{0, 0, 0.20, 0, 0, 0};   ///< the marker centre as a TCP offset from the flange [m, rad]
  SphereDetectorConfig detector{};              ///< radius: the marker's
  int min_poses = 4;                            ///< fewest observations, >= 3
  double min_spread = 0.05;                     ///< [m] spread of the marker positions across their line, > 0
  double outlier_threshold = 0.03;              ///< [m] residual above which an observation is dropped, > 0
};
/// Throws std::invalid_argument naming the field, its value and the limit.
void validate(const CalibrationConfig& config);

struct Observation {
  ur::Vec6 q{};                 ///< joint positions [rad]
  Vec3 base{};                  ///< marker centre by forward kinematics [m]
  SphereDetection detection;    ///< in the camera frame (found = false: the marker was not seen)
  std::string label;            ///< where it came from ("frame 3", a file name)
};

struct CalibrationResult {
  ur::Transform camera_to_base{};   ///< x_base = R x_camera + p
  ur::Vec6 extrinsic{};             ///< the same as (x, y, z, rx, ry, rz): position [m] + rotation vector [rad]
  double rms = 0;                   ///< [m]
  double max = 0;                   ///< [m]
  int used = 0;                     ///< observations in the fit
  std::vector<int> dropped;         ///< observation indices dropped as outliers
  std::vector<int> not_seen;        ///< observation indices where no marker was found
  std::vector<double> residuals;    ///< per observation [m] (NaN: not seen or dropped as an outlier)
};

class CameraCalibrator {
 public:
  explicit CameraCalibrator(const CalibrationConfig& config);
  const CalibrationConfig& config() const noexcept { return cfg_; }

  /// Detects the marker in `image` with the arm at `q` and keeps the observation (seen or not). Returns it.
  const Observation& add(const safety::DepthImageView& image, const ur::Vec6& q, const std::string& label = "");
  /// Keeps an observation made elsewhere (tests, a second camera).
  void add(const Observation& observation) { obs_.push_back(observation); }
  const std::vector<Observation>& observations() const noexcept { return obs_; }
  void clear() noexcept { obs_.clear(); }

  /// Solves over the observations with a detected marker. Throws CalibrationError (too few, collinear, ...).
  CalibrationResult solve() const;

 private:
  CalibrationConfig cfg_;
  SphereDetector detector_;
  std::vector<Observation> obs_;
};

/// The marker centre in the base frame at joint positions q.
Vec3 marker_position(const CalibrationConfig& config, const ur::Vec6& q) noexcept;

/// "x y z rx ry rz" style text for reports: "[0.1, -2.0, 1.2, 1.57, 0, 0]" with `digits` decimals.
std::string format_pose(const ur::Vec6& pose, int digits = 6);

}  // namespace pbd::vision
