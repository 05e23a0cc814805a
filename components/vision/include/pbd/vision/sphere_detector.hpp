// pbd::vision — a sphere of known radius found in a depth image (no DDS).
//
// The calibration marker (a ball on the tool) and the hand-held ball of the vision demo capture are both
// spheres of known radius r. In a depth image a sphere facing the camera is a local depth minimum whose
// neighbourhood fits the sphere's surface, with the background farther behind its silhouette. Detection:
//  1. every seed_step-th pixel (inside the region of interest and, if given, the foreground mask) with a
//     reading is a seed when at least 3 of the 4 pixels 0.7 projected radii left, right, above and below
//     it are farther by 0.1 r (or have no reading): the sphere's front point is the nearest of its disc;
//     seeds whose ring (below) leaves the image, or where the depth tolerance exceeds r / 2 (too far for
//     the sphere's shape to show), are skipped;
//  2. each seed is the hypothesis "this pixel is the point of the sphere nearest the camera along its ray":
//     centre c = p + r p/|p|; projected radius R = fx r / c_z;
//  3. score = (fraction of the disc's pixels within 0.85 R whose point lies within `tolerance` of the
//     sphere) x (fraction of the ring at 1.3-1.7 R that is behind c_z or has no reading); a plane, the arm's
//     thicker links or a person's torso fit only along a line of tangency, and are not surrounded by
//     background;
//  4. the best 8 distinct hypotheses above min_disc_fraction and min_ring_fraction are kept; the best is
//     refined: Gauss-Newton on the centre over the inlier points within 0.9 projected radii (grazing edge
//     pixels and what touches the ball, a forearm or a stick, stay out; sum of (|p - c| - r)^2, inliers chosen
//     again each iteration), then a fit with a free radius over the same points must agree with r within
//     radius_tolerance (the arm's capsule ends are spheres too, of other radii); else the next one.
// The tolerance at depth z is 2.5 sigma (1.4e-3 z^2) + half a disparity step + tolerance_margin.
//
// Threading: one instance per thread. detect() is noexcept and allocates nothing (buffers sized at
// construction); the constructor throws std::invalid_argument naming the field, the value and the limit.
#pragma once

#include <pbd/safety/depth.hpp>
#include <pbd/ur/kinematics.hpp>

#include <cstdint>
#include <vector>

namespace pbd::vision {

using ur::Vec3;

struct SphereDetectorConfig {
  safety::Intrinsics intrinsics{};
  int width = safety::kDepthWidth;            ///< [px]
  int height = safety::kDepthHeight;          ///< [px]
  safety::DepthUnit unit = safety::DepthUnit::RawDisparity;
  double radius = 0.035;                      ///< sphere radius [m], (0.005, 0.5]; differ from the arm's link radii (0.05-0.095 m)
  double min_range = 0.5;                     ///< nearer readings are ignored [m]
  double max_range = 3.5;                     ///< farther readings are ignored [m]
  int seed_step = 2;                          ///< seed grid [px], 1..16
  double tolerance_margin = 0.002;            ///< added to the noise tolerance [m], >= 0
  double min_disc_fraction = 0.6;             ///< [0, 1]
  double min_ring_fraction = 0.75;            ///< [0, 1]
  int min_inliers = 20;                       ///< fewest points of the refined fit, >= 4
  double radius_tolerance = 0.2;              ///< a free-radius fit must agree with `radius` within this fraction, (0, 1]
};
/// Throws std::invalid_argument naming the field, its value and the limit.
void validate(const SphereDetectorConfig& config);

/// A pixel rectangle [u0, u1) x [v0, v1); empty (u1 <= u0): the whole image.
struct Roi {
  int u0 = 0, v0 = 0, u1 = 0, v1 = 0;
};

struct SphereDetection {
  bool found = false;
  Vec3 centre{};                 ///< sphere centre in the camera's optical frame (x right, y down, z forward) [m]
  double u = 0, v = 0;           ///< its projection [px]
  double radius_px = 0;          ///< projected radius [px]
  double score = 0;              ///< disc fraction x ring fraction of the best hypothesis [0, 1]
  double fit_rms = 0;            ///< RMS of |p - c| - r over the inliers [m]
  int inliers = 0;               ///< points of the fit
  int seeds = 0;                 ///< hypotheses scored
};

class SphereDetector {
 public:
  explicit SphereDetector(const SphereDetectorConfig& config);
  const SphereDetectorConfig& config() const noexcept { return cfg_; }

  /// Finds the best sphere in `image` (width*height values in config().unit). `mask` (optional,
  /// width*height): only pixels with mask != 0 may be seeds (the fit uses every pixel). Never throws;
  /// a frame of the wrong size gives found = false.
  SphereDetection detect(const safety::DepthImageView& image, const std::uint8_t* mask = nullptr,
                         Roi roi = {}) noexcept;

  /// The depth [m] of the last detect()'s pixels (0: no reading or out of range).
  const std::vector<float>& depth() const noexcept { return z_; }

 private:
  double tolerance(double z) const noexcept;
  Vec3 point(int u, int v) const noexcept;
  double score(const Vec3& c, double& disc) const noexcept;
  int refine(Vec3& c, double tol, double& rms) const noexcept;
  double fitted_radius(const Vec3& c, double tol) const noexcept;

  SphereDetectorConfig cfg_;
  std::vector<float> lut_;      // code -> metres (0: none / out of range)
  std::vector<float> z_;        // per pixel [m]
  std::vector<float> rx_, ry_;  // (u - cx) / fx, (v - cy) / fy
};

}  // namespace pbd::vision
