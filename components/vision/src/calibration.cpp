// pbd::vision — camera-to-base calibration (see calibration.hpp).
#include <pbd/vision/calibration.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

namespace pbd::vision {

namespace {

std::string num(double v, int digits = 4) {
  std::ostringstream s;
  s << std::setprecision(digits) << v;
  return s.str();
}

}  // namespace

double spread_across_line(const std::vector<Vec3>& points) {
  if (points.size() < 2) return 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Vec3& p : points) mean += Eigen::Vector3d(p[0], p[1], p[2]);
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const Vec3& p : points) {
    const Eigen::Vector3d d = Eigen::Vector3d(p[0], p[1], p[2]) - mean;
    C += d * d.transpose();
  }
  C /= static_cast<double>(points.size());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);   // ascending eigenvalues
  return std::sqrt(std::max(0.0, es.eigenvalues()[0] + es.eigenvalues()[1]));
}

RigidFit fit_rigid(const std::vector<Vec3>& from, const std::vector<Vec3>& to, double min_spread) {
  if (from.size() != to.size())
    throw CalibrationError("point pairs: " + std::to_string(from.size()) + " camera points but " + std::to_string(to.size()) +
                           " base points");
  if (from.size() < 3)
    throw CalibrationError("too few point pairs: " + std::to_string(from.size()) + " (a rigid transform needs at least 3 " +
                           "non-collinear ones)");
  for (std::size_t i = 0; i < from.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(from[i][k]) || !std::isfinite(to[i][k]))
        throw CalibrationError("point pair " + std::to_string(i) + " has a non-finite coordinate");
  for (const auto* set : {&to, &from}) {
    const double s = spread_across_line(*set);
    if (s < min_spread)
      throw CalibrationError(std::string("the ") + (set == &to ? "base" : "camera") + " points are (nearly) collinear: " +
                             "their spread across the best-fit line is " + num(s * 1000, 3) + " mm < min_spread " +
                             num(min_spread * 1000, 3) + " mm; add poses away from that line");
  }
  const std::size_t n = from.size();
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    ca += Eigen::Vector3d(from[i][0], from[i][1], from[i][2]);
    cb += Eigen::Vector3d(to[i][0], to[i][1], to[i][2]);
  }
  ca /= static_cast<double>(n);
  cb /= static_cast<double>(n);
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i)
    H += (Eigen::Vector3d(from[i][0], from[i][1], from[i][2]) - ca) * (Eigen::Vector3d(to[i][0], to[i][1], to[i][2]) - cb).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (V * U.transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Eigen::Matrix3d R = V * D * U.transpose();
  const Eigen::Vector3d p = cb - R * ca;
  RigidFit fit;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) fit.transform.R[r][c] = R(r, c);
    fit.transform.p[r] = p[r];
  }
  double ss = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d e = R * Eigen::Vector3d(from[i][0], from[i][1], from[i][2]) + p - Eigen::Vector3d(to[i][0], to[i][1], to[i][2]);
    fit.residuals.push_back(e.norm());
    ss += e.squaredNorm();
    fit.max = std::max(fit.max, e.norm());
  }
  fit.rms = std::sqrt(ss / static_cast<double>(n));
  return fit;
}

void validate(const CalibrationConfig& c) {
  validate(c.detector);
  if (c.min_poses < 3) throw std::invalid_argument("min_poses = " + std::to_string(c.min_poses) + " must be >= 3");
  if (!(c.min_spread > 0)) throw std::invalid_argument("min_spread = " + num(c.min_spread) + " m must be > 0");
  if (!(c.outlier_threshold > 0)) throw std::invalid_argument("outlier_threshold = " + num(c.outlier_threshold) + " m must be > 0");
  for (int i = 0; i < 6; ++i)
    if (!std::isfinite(c.marker_offset[i])) throw std::invalid_argument("marker_offset[" + std::to_string(i) + "] is not finite");
}

Vec3 marker_position(const CalibrationConfig& config, const ur::Vec6& q) noexcept {
  return ur::forward_tcp(ur::arm(config.model), q, config.marker_offset).p;
}

CameraCalibrator::CameraCalibrator(const CalibrationConfig& config) : cfg_((validate(config), config)), detector_(config.detector) {}

const Observation& CameraCalibrator::add(const safety::DepthImageView& image, const ur::Vec6& q, const std::string& label) {
  Observation o;
  o.q = q;
  o.base = marker_position(cfg_, q);
  o.detection = detector_.detect(image);
  o.label = label.empty() ? "observation " + std::to_string(obs_.size()) : label;
  obs_.push_back(o);
  return obs_.back();
}

CalibrationResult CameraCalibrator::solve() const {
  CalibrationResult res;
  std::vector<int> idx;
  for (std::size_t i = 0; i < obs_.size(); ++i) {
    if (obs_[i].detection.found) idx.push_back(static_cast<int>(i));
    else res.not_seen.push_back(static_cast<int>(i));
  }
  auto too_few = [&](std::size_t have) {
    std::string m = "too few poses with the marker seen: " + std::to_string(have) + " < min_poses " +
                    std::to_string(cfg_.min_poses) + " (" + std::to_string(obs_.size()) + " poses";
    if (!res.not_seen.empty()) {
      m += "; not seen in:";
      for (std::size_t k = 0; k < res.not_seen.size() && k < 8; ++k) m += " " + obs_[static_cast<std::size_t>(res.not_seen[k])].label;
      if (res.not_seen.size() > 8) m += " ...";
    }
    if (!res.dropped.empty()) m += "; " + std::to_string(res.dropped.size()) + " dropped as outliers";
    return CalibrationError(m + ")");
  };
  if (static_cast<int>(idx.size()) < cfg_.min_poses) throw too_few(idx.size());
  for (;;) {
    std::vector<Vec3> cam, base;
    for (int i : idx) {
      cam.push_back(obs_[static_cast<std::size_t>(i)].detection.centre);
      base.push_back(obs_[static_cast<std::size_t>(i)].base);
    }
    const RigidFit fit = fit_rigid(cam, base, cfg_.min_spread);
    const auto worst = std::max_element(fit.residuals.begin(), fit.residuals.end()) - fit.residuals.begin();
    if (fit.max > cfg_.outlier_threshold) {
      if (static_cast<int>(idx.size()) - 1 < cfg_.min_poses) {
        res.dropped.push_back(idx[static_cast<std::size_t>(worst)]);
        throw CalibrationError("residual of " + obs_[static_cast<std::size_t>(idx[static_cast<std::size_t>(worst)])].label + " is " +
                               num(fit.max * 1000, 3) + " mm > outlier_threshold " + num(cfg_.outlier_threshold * 1000, 3) +
                               " mm and dropping it leaves fewer than min_poses " + std::to_string(cfg_.min_poses) +
                               " (check the marker offset and the robot poses)");
      }
      res.dropped.push_back(idx[static_cast<std::size_t>(worst)]);
      idx.erase(idx.begin() + worst);
      continue;
    }
    res.camera_to_base = fit.transform;
    res.extrinsic = ur::transform_to_pose(fit.transform);
    res.rms = fit.rms;
    res.max = fit.max;
    res.used = static_cast<int>(idx.size());
    res.residuals.assign(obs_.size(), std::numeric_limits<double>::quiet_NaN());
    for (std::size_t k = 0; k < idx.size(); ++k) res.residuals[static_cast<std::size_t>(idx[k])] = fit.residuals[k];
    std::sort(res.dropped.begin(), res.dropped.end());
    return res;
  }
}

std::string format_pose(const ur::Vec6& pose, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << "[";
  for (int i = 0; i < 6; ++i) s << (i ? ", " : "") << pose[i];
  s << "]";
  return s.str();
}

}  // namespace pbd::vision
