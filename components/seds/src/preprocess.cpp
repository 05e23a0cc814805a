// Preprocessing: validation, trimming, resampling, velocities, target, scaling. See preprocess.hpp.
#include "pbd/seds/preprocess.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace pbd::seds {
namespace {

std::string demo_name(const DemoSet& s, size_t n) {
  std::string r = "demo " + std::to_string(n);
  if (!s.demos[n].source.empty()) r += " (" + s.demos[n].source + ")";
  return r;
}

[[noreturn]] void opt_error(const std::string& field, double v, const std::string& limit) {
  std::ostringstream os;
  os << "preprocess: option " << field << " = " << v << " is invalid (" << limit << ")";
  throw Error(os.str());
}

std::string vec_str(const Eigen::VectorXd& v) {
  std::ostringstream os;
  os.precision(6);
  os << "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) os << (i ? ", " : "") << v(i);
  os << "]";
  return os.str();
}

Demo take(const Demo& d, Eigen::Index a, Eigen::Index b) {  // samples a..b inclusive
  Demo r;
  r.source = d.source;
  r.t.assign(d.t.begin() + a, d.t.begin() + b + 1);
  r.pos = d.pos.middleCols(a, b - a + 1);
  if (d.vel.size()) r.vel = d.vel.middleCols(a, b - a + 1);
  return r;
}

}  // namespace

void validate(const DemoSet& s, int min_points) {
  if (s.demos.empty()) throw Error("demos '" + s.name + "': no demonstrations");
  const Eigen::Index d = s.demos.front().pos.rows();
  for (size_t n = 0; n < s.demos.size(); ++n) {
    const Demo& dm = s.demos[n];
    const std::string who = demo_name(s, n);
    const Eigen::Index N = dm.pos.cols();
    if (dm.pos.rows() < 1 || dm.pos.rows() > 7)
      throw Error(who + ": dimension " + std::to_string(dm.pos.rows()) + " outside 1..7");
    if (dm.pos.rows() != d)
      throw Error(who + ": dimension " + std::to_string(dm.pos.rows()) + " differs from demo 0's " + std::to_string(d));
    if (N < min_points)
      throw Error(who + ": " + std::to_string(N) + " samples, at least " + std::to_string(min_points) + " are needed");
    if (static_cast<Eigen::Index>(dm.t.size()) != N)
      throw Error(who + ": " + std::to_string(dm.t.size()) + " time stamps for " + std::to_string(N) + " samples");
    for (Eigen::Index j = 0; j < N; ++j) {
      if (!std::isfinite(dm.t[j])) throw Error(who + ": non-finite time at sample " + std::to_string(j + 1));
      if (j > 0 && !(dm.t[j] > dm.t[j - 1])) {
        std::ostringstream os;
        os << who << ": time not strictly increasing at sample " << j + 1 << " (" << dm.t[j] << " after " << dm.t[j - 1] << ")";
        throw Error(os.str());
      }
      if (!dm.pos.col(j).allFinite()) throw Error(who + ": non-finite position at sample " + std::to_string(j + 1));
    }
    if (dm.vel.size()) {
      if (dm.vel.rows() != d || dm.vel.cols() != N) throw Error(who + ": vel is not d×N");
      if (!dm.vel.allFinite()) throw Error(who + ": non-finite velocity");
    }
  }
}

Eigen::MatrixXd forward_difference(const Eigen::MatrixXd& pos, const std::vector<double>& t) {
  const Eigen::Index N = pos.cols();
  Eigen::MatrixXd v = Eigen::MatrixXd::Zero(pos.rows(), N);
  for (Eigen::Index j = 0; j + 1 < N; ++j) v.col(j) = (pos.col(j + 1) - pos.col(j)) / (t[j + 1] - t[j]);
  return v;
}

Eigen::MatrixXd savitzky_golay(const Eigen::MatrixXd& pos, const std::vector<double>& t, int W, int p,
                               Eigen::MatrixXd* smoothed) {
  const Eigen::Index N = pos.cols(), d = pos.rows();
  if (p < 1 || p > 6) opt_error("sg_order", p, "1..6");
  if (W < p + 2 || W % 2 == 0) opt_error("sg_window", W, "odd and >= sg_order + 2");
  if (W > N) throw Error("preprocess: sg_window = " + std::to_string(W) + " exceeds the demo's " + std::to_string(N) + " samples");
  Eigen::MatrixXd v(d, N);
  if (smoothed) smoothed->resize(d, N);
  Eigen::MatrixXd V(W, p + 1), Y(W, d);
  for (Eigen::Index j = 0; j < N; ++j) {
    const Eigen::Index a = std::clamp<Eigen::Index>(j - W / 2, 0, N - W);
    const double h = (t[a + W - 1] - t[a]) / (W - 1);
    for (int r = 0; r < W; ++r) {
      const double tau = (t[a + r] - t[j]) / h;
      double pw = 1.0;
      for (int c = 0; c <= p; ++c) { V(r, c) = pw; pw *= tau; }
      Y.row(r) = pos.col(a + r).transpose();
    }
    const Eigen::MatrixXd C = V.colPivHouseholderQr().solve(Y);  // (p+1)×d
    v.col(j) = C.row(1).transpose() / h;
    if (smoothed) smoothed->col(j) = C.row(0).transpose();
  }
  return v;
}

Demo resample(const Demo& dm, int n, ResampleMode mode) {
  if (mode == ResampleMode::None) return dm;
  if (n < 3) opt_error("resample_points", n, ">= 3");
  const Eigen::Index N = dm.pos.cols();
  std::vector<double> u(N);  // parameter: time or arc length
  if (mode == ResampleMode::Time) {
    u = dm.t;
  } else {
    u[0] = 0.0;
    for (Eigen::Index j = 1; j < N; ++j) u[j] = u[j - 1] + (dm.pos.col(j) - dm.pos.col(j - 1)).norm();
    if (!(u[N - 1] > 0)) throw Error((dm.source.empty() ? std::string("demo") : dm.source) + ": zero path length, cannot resample by arc length");
  }
  Demo r;
  r.source = dm.source;
  r.t.resize(n);
  r.pos.resize(dm.pos.rows(), n);
  const bool vel = dm.vel.size() != 0;
  if (vel) r.vel.resize(dm.vel.rows(), n);
  Eigen::Index k = 0;
  for (int i = 0; i < n; ++i) {
    const double s = (i == n - 1) ? u[N - 1] : u[0] + (u[N - 1] - u[0]) * i / (n - 1);
    while (k + 2 < N && u[k + 1] < s) ++k;
    while (k + 2 < N && u[k + 1] <= s && u[k + 1] == u[k]) ++k;
    const double span = u[k + 1] - u[k];
    const double a = span > 0 ? std::clamp((s - u[k]) / span, 0.0, 1.0) : 1.0;
    r.pos.col(i) = (1 - a) * dm.pos.col(k) + a * dm.pos.col(k + 1);
    r.t[i] = (1 - a) * dm.t[k] + a * dm.t[k + 1];
    if (vel) r.vel.col(i) = (1 - a) * dm.vel.col(k) + a * dm.vel.col(k + 1);
  }
  r.t[0] = dm.t[0];
  r.t[n - 1] = dm.t[N - 1];
  for (int i = 1; i < n; ++i)
    if (!(r.t[i] > r.t[i - 1])) throw Error(dm.source + ": resampling produced non-increasing time stamps");
  return r;
}

namespace {

DemoSet prepare_impl(const DemoSet& in, const PreprocessOptions& o, Eigen::VectorXd& target, std::ostringstream& rec) {
  validate(in);
  if (!(o.trim_speed >= 0 && o.trim_speed < 1)) opt_error("trim_speed", o.trim_speed, "0 <= value < 1");
  if (o.resample != ResampleMode::None && o.resample_points < 3) opt_error("resample_points", o.resample_points, ">= 3");
  if (o.subsample < 1) opt_error("subsample", o.subsample, ">= 1");
  if (o.scale_mode == ScaleMode::Fixed && !(o.fixed_scale > 0 && std::isfinite(o.fixed_scale)))
    opt_error("fixed_scale", o.fixed_scale, "> 0");
  const int d = in.dim();
  if (o.target.size() != 0 && (o.target.size() != d || !o.target.allFinite()))
    throw Error("preprocess: target has " + std::to_string(o.target.size()) + " entries (or is not finite), dimension is " + std::to_string(d));
  DemoSet s;
  s.name = in.name;
  s.units = in.units;
  s.frame = in.frame;
  int trimmed_front = 0, trimmed_back = 0;
  for (size_t n = 0; n < in.demos.size(); ++n) {
    Demo dm = in.demos[n];
    if (o.trim_speed > 0) {
      const Eigen::Index N = dm.pos.cols();
      Eigen::VectorXd sp(N - 1);
      for (Eigen::Index j = 0; j + 1 < N; ++j) sp(j) = (dm.pos.col(j + 1) - dm.pos.col(j)).norm() / (dm.t[j + 1] - dm.t[j]);
      const double peak = sp.maxCoeff();
      if (!(peak > 0)) throw Error("preprocess: " + demo_name(in, n) + " does not move (peak speed 0)");
      const double thr = o.trim_speed * peak;
      Eigen::Index a = 0, b = N - 2;
      while (a < N - 1 && sp(a) < thr) ++a;
      while (b > a && sp(b) < thr) --b;
      // keep samples a .. b+1
      if (b + 1 - a + 1 < 3)
        throw Error("preprocess: " + demo_name(in, n) + ": fewer than 3 samples left after trimming still ends (trim_speed = " + std::to_string(o.trim_speed) + ")");
      trimmed_front += static_cast<int>(a);
      trimmed_back += static_cast<int>(N - 1 - (b + 1));
      dm = take(dm, a, b + 1);
    }
    const double t0 = dm.t.front();
    for (double& t : dm.t) t -= t0;
    dm = resample(dm, o.resample_points, o.resample);
    switch (o.velocity) {
      case VelocityMethod::ForwardDifference: dm.vel = forward_difference(dm.pos, dm.t); break;
      case VelocityMethod::SavitzkyGolay: {
        Eigen::MatrixXd sm;
        try {
          dm.vel = savitzky_golay(dm.pos, dm.t, o.sg_window, o.sg_order, o.sg_smooth_positions ? &sm : nullptr);
        } catch (const Error& e) {
          throw Error(demo_name(in, n) + ": " + e.what());
        }
        if (o.sg_smooth_positions) dm.pos = sm;
        break;
      }
      case VelocityMethod::Recorded:
        if (dm.vel.cols() != dm.pos.cols() || dm.vel.rows() != dm.pos.rows())
          throw Error("preprocess: " + demo_name(in, n) + " has no recorded velocities (VelocityMethod::Recorded)");
        break;
    }
    s.demos.push_back(std::move(dm));
  }
  // Target and end-point check.
  bool mean_target = o.target.size() == 0;
  if (mean_target) {
    target = Eigen::VectorXd::Zero(d);
    for (const Demo& dm : s.demos) target += dm.pos.rightCols(1);
    target /= static_cast<double>(s.demos.size());
  } else {
    target = o.target;
  }
  double extent = 0.0;
  for (const Demo& dm : s.demos) extent = std::max(extent, (dm.pos.colwise() - target).colwise().norm().maxCoeff());
  if (o.end_tolerance > 0) {
    const double limit = o.end_tolerance * extent;
    for (size_t n = 0; n < s.demos.size(); ++n) {
      const double dist = (s.demos[n].pos.rightCols(1) - target).norm();
      if (dist > limit) {
        std::ostringstream os;
        os << "preprocess: " << demo_name(in, n) << " ends " << dist << " " << in.units << " from the "
           << (mean_target ? "mean end point " : "target ") << vec_str(target) << "; the limit is end_tolerance "
           << o.end_tolerance << " × extent " << extent << " = " << limit << " " << in.units
           << " (demos must end at a common target; raise end_tolerance or use shift_to_target)";
        throw Error(os.str());
      }
    }
  }
  if (o.shift_to_target)
    for (Demo& dm : s.demos) {
      const Eigen::VectorXd off = target - dm.pos.rightCols(1);
      dm.pos.colwise() += off;
    }
  const char* vm = o.velocity == VelocityMethod::ForwardDifference ? "forward-difference"
                   : o.velocity == VelocityMethod::SavitzkyGolay   ? "savitzky-golay"
                                                                   : "recorded";
  rec << "velocity=" << vm;
  if (o.velocity == VelocityMethod::SavitzkyGolay)
    rec << "(window=" << o.sg_window << ",order=" << o.sg_order << (o.sg_smooth_positions ? ",smooth" : "") << ")";
  if (o.trim_speed > 0) rec << "; trim=" << o.trim_speed << "xpeak (" << trimmed_front << "+" << trimmed_back << " samples)";
  if (o.resample != ResampleMode::None)
    rec << "; resample=" << (o.resample == ResampleMode::Time ? "time:" : "arclength:") << o.resample_points;
  rec << "; target=" << (mean_target ? "mean-end " : "given ") << vec_str(target) << " " << in.units;
  if (o.end_tolerance > 0) rec << "; end_tolerance=" << o.end_tolerance;
  if (o.shift_to_target) rec << "; shifted-to-target";
  return s;
}

}  // namespace

DemoSet prepare_demos(const DemoSet& demos, const PreprocessOptions& o, Eigen::VectorXd* target_out) {
  Eigen::VectorXd target;
  std::ostringstream rec;
  DemoSet s = prepare_impl(demos, o, target, rec);
  if (target_out) *target_out = target;
  return s;
}

TrainingSet preprocess(const DemoSet& demos, const PreprocessOptions& o) {
  Eigen::VectorXd target;
  std::ostringstream rec;
  rec.precision(6);
  const DemoSet s = prepare_impl(demos, o, target, rec);
  const int d = s.dim();
  double scale = 1.0;
  const char* sm = "none";
  if (o.scale_mode == ScaleMode::Rms || o.scale_mode == ScaleMode::MaxDistance) {
    double sum = 0.0, mx = 0.0;
    long cnt = 0;
    for (const Demo& dm : s.demos) {
      const Eigen::VectorXd r = (dm.pos.colwise() - target).colwise().norm();
      sum += r.squaredNorm();
      mx = std::max(mx, r.maxCoeff());
      cnt += r.size();
    }
    scale = o.scale_mode == ScaleMode::Rms ? std::sqrt(sum / static_cast<double>(cnt)) : mx;
    sm = o.scale_mode == ScaleMode::Rms ? "rms" : "max-distance";
    if (!(scale > 1e-300) || !std::isfinite(scale))
      throw Error("preprocess: every sample is at the target; cannot choose a scale");
  } else if (o.scale_mode == ScaleMode::Fixed) {
    scale = o.fixed_scale;
    sm = "fixed";
  }
  TrainingSet ts;
  int total = 0;
  std::vector<std::vector<Eigen::Index>> keep(s.demos.size());
  for (size_t n = 0; n < s.demos.size(); ++n) {
    const Eigen::Index N = s.demos[n].pos.cols();
    for (Eigen::Index j = 0; j < N; j += o.subsample) keep[n].push_back(j);
    if (keep[n].back() != N - 1) keep[n].push_back(N - 1);
    total += static_cast<int>(keep[n].size());
  }
  ts.x.resize(d, total);
  ts.xd.resize(d, total);
  int c = 0;
  for (size_t n = 0; n < s.demos.size(); ++n) {
    const Demo& dm = s.demos[n];
    std::vector<double> tt;
    for (Eigen::Index j : keep[n]) {
      ts.x.col(c) = (dm.pos.col(j) - target) / scale;
      ts.xd.col(c) = dm.vel.col(j) / scale;
      tt.push_back(dm.t[j]);
      ++c;
    }
    ts.lengths.push_back(static_cast<int>(keep[n].size()));
    ts.t.push_back(std::move(tt));
  }
  ts.target = target;
  ts.scale = scale;
  ts.units = demos.units;
  ts.frame = demos.frame;
  rec << "; scale=" << sm << " " << scale << " " << demos.units;
  if (o.subsample > 1) rec << "; subsample=" << o.subsample;
  rec << "; demos=" << s.demos.size() << ", samples=" << total;
  ts.preprocessing = rec.str();
  return ts;
}

}  // namespace pbd::seds
