// pbd::seds — from recorded demonstrations to a normalised TrainingSet.
//
// Steps, in this order (each optional except validation, target and scaling):
//   1. validate the DemoSet;
//   2. trim still samples at both ends of each demo (speed below trim_speed × that demo's peak speed);
//   3. resample each demo to `resample_points` samples, uniformly in time or in arc length (linear interpolation
//      of positions, and of time stamps for arc length);
//   4. estimate velocities: forward difference (ẋ_j = (x_{j+1} − x_j)/(t_{j+1} − t_j), last sample 0, as in the
//      seed report) or a Savitzky–Golay differentiator (local least-squares polynomial of order sg_order over
//      sg_window samples, on the actual time stamps; windows are shifted inwards at the ends), or the recorded
//      Demo::vel;
//   5. target: given, or the mean of the demos' end points; demos ending farther than end_tolerance from it
//      are an error naming the demo (optionally each demo is then translated to end exactly at the target);
//   6. scale: x̃ = (x − target)/scale, dx̃ = ẋ/scale, with scale from ScaleMode;
//   7. optional subsampling (every n-th sample, keeping each demo's last one).
#pragma once

#include "pbd/seds/types.hpp"

#include <string>

namespace pbd::seds {

/// How velocities are estimated.
enum class VelocityMethod {
  ForwardDifference,   ///< (x_{j+1} − x_j)/(t_{j+1} − t_j); last sample 0 (report §3.2)
  SavitzkyGolay,       ///< derivative of a local least-squares polynomial (smoothing)
  Recorded             ///< use Demo::vel (error if a demo has none)
};

/// How demos are resampled.
enum class ResampleMode {
  None,                ///< keep the samples
  Time,                ///< N samples uniformly in time between the first and last stamp
  ArcLength            ///< N samples uniformly in arc length; time stamps interpolated likewise
};

/// How the normalisation scale is chosen.
enum class ScaleMode {
  None,                ///< scale = 1
  Rms,                 ///< scale = sqrt(mean ‖x − target‖²) over all samples (default: data O(1))
  MaxDistance,         ///< scale = max ‖x − target‖ over all samples
  Fixed                ///< scale = PreprocessOptions::fixed_scale
};

/// Options of `preprocess`. Lengths are in the data's own unit, times in seconds.
struct PreprocessOptions {
  VelocityMethod velocity = VelocityMethod::ForwardDifference;  ///< velocity estimator
  int sg_window = 9;             ///< Savitzky–Golay window [samples], odd, ≥ sg_order + 2, ≤ the demo's length
  int sg_order = 3;              ///< Savitzky–Golay polynomial order, 1..6
  bool sg_smooth_positions = false;  ///< also replace positions by the fitted polynomial's value (denoising)
  double trim_speed = 0.0;       ///< trim still ends: speed < trim_speed × peak speed; 0..1, 0 = off
  ResampleMode resample = ResampleMode::None;  ///< resampling mode
  int resample_points = 0;       ///< samples per demo after resampling, ≥ 3 (required unless None)
  Eigen::VectorXd target;        ///< attractor [data unit]; empty = mean end point of the demos
  double end_tolerance = 0.05;   ///< max distance of a demo's end point from the target, as a fraction of the
                                 ///< largest distance of any sample to the target; ≤ 0 = no check
  bool shift_to_target = false;  ///< translate each demo so that its last sample is exactly the target
  ScaleMode scale_mode = ScaleMode::Rms;  ///< normalisation scale
  double fixed_scale = 1.0;      ///< scale for ScaleMode::Fixed [data unit per normalised unit], > 0
  int subsample = 1;             ///< keep every n-th sample (and the last), ≥ 1
};

/// Checks a DemoSet: at least one demo; every demo with ≥ `min_points` samples, t and pos sizes equal,
/// strictly increasing finite t, finite positions, same dimension 1..7, vel empty or d×N and finite.
/// Throws Error naming the demo index and its source, the sample (1-based) and the value.
void validate(const DemoSet& demos, int min_points = 3);

/// Velocities of one demo by forward difference (last column 0).
Eigen::MatrixXd forward_difference(const Eigen::MatrixXd& pos, const std::vector<double>& t);
/// Savitzky–Golay (local polynomial) derivative of one demo; `smoothed` (if not null) gets the fitted positions.
Eigen::MatrixXd savitzky_golay(const Eigen::MatrixXd& pos, const std::vector<double>& t, int window, int order,
                               Eigen::MatrixXd* smoothed = nullptr);
/// One demo resampled to n samples (positions and vel if present, linear interpolation).
Demo resample(const Demo& demo, int n, ResampleMode mode);

/// Runs the pipeline above. Throws Error on invalid data or options (naming the demo / option and limit).
/// The result's `preprocessing` string records every step and its parameters.
TrainingSet preprocess(const DemoSet& demos, const PreprocessOptions& options = {});

/// The demos after steps 1–3 and 5 (trim, resample, target shift) in original units, with the estimated
/// velocities in Demo::vel — what a model should be compared with. `target_out` receives the target.
DemoSet prepare_demos(const DemoSet& demos, const PreprocessOptions& options, Eigen::VectorXd* target_out = nullptr);

}  // namespace pbd::seds
