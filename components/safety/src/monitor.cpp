#include "pbd/safety/monitor.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <sstream>
#include <stdexcept>

namespace pbd::safety {

using ur::Capsule;
using ur::Vec3;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

[[noreturn]] void bad(const char* field, double value, const char* limit) {
  std::ostringstream s;
  s << field << " = " << value << " is invalid: " << limit;
  throw std::invalid_argument(s.str());
}
void check(bool ok, const char* field, double value, const char* limit) {
  if (!ok) bad(field, value, limit);
}
bool finite(double v) { return std::isfinite(v); }

inline Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline Vec3 add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
inline Vec3 mul(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

inline double point_segment_sq(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = sub(b, a), ap = sub(p, a);
  const double L = dot(ab, ab);
  double t = L > 0 ? dot(ap, ab) / L : 0;
  t = std::clamp(t, 0.0, 1.0);
  const Vec3 d = sub(ap, mul(ab, t));
  return dot(d, d);
}

/// Closest points of segments p1-q1 and p2-q2 (Ericson, Real-Time Collision Detection 5.1.9).
inline double segment_segment_sq(const Vec3& p1, const Vec3& q1, const Vec3& p2, const Vec3& q2, double& s, double& t) {
  const Vec3 d1 = sub(q1, p1), d2 = sub(q2, p2), r = sub(p1, p2);
  const double a = dot(d1, d1), e = dot(d2, d2), f = dot(d2, r);
  constexpr double eps = 1e-18;
  if (a <= eps && e <= eps) {
    s = t = 0;
    return dot(r, r);
  }
  if (a <= eps) {
    s = 0;
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = dot(d1, r);
    if (e <= eps) {
      t = 0;
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = dot(d1, d2), den = a * e - b * b;
      s = den > eps ? std::clamp((b * f - c * e) / den, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  const Vec3 c1 = add(p1, mul(d1, s)), c2 = add(p2, mul(d2, t));
  const Vec3 d = sub(c1, c2);
  return dot(d, d);
}

/// The part [z_in, z_out] of the ray p(z) = t + z d (z >= 0) inside `box`; false if it misses.
bool ray_box(const Vec3& t, const Vec3& d, const Box& box, double& z_in, double& z_out) {
  const double lo[3] = {box.x_min, box.y_min, box.z_min}, hi[3] = {box.x_max, box.y_max, box.z_max};
  z_in = 0;
  z_out = kInf;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < 1e-12) {
      if (t[k] < lo[k] || t[k] > hi[k]) return false;
      continue;
    }
    double a = (lo[k] - t[k]) / d[k], b = (hi[k] - t[k]) / d[k];
    if (a > b) std::swap(a, b);
    z_in = std::max(z_in, a);
    z_out = std::min(z_out, b);
  }
  return z_out > z_in;
}

std::int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

}  // namespace

const char* zone_name(Zone z) noexcept {
  switch (z) {
    case Zone::Clear: return "clear";
    case Zone::Slow: return "slow";
    case Zone::Stop: return "stop";
  }
  return "?";
}

const char* fault_name(Fault f) noexcept {
  switch (f) {
    case Fault::None: return "none";
    case Fault::NoFrame: return "no fresh frame";
    case Fault::InvalidPixels: return "too many invalid pixels";
    case Fault::Deadline: return "processing over its deadline";
    case Fault::StaleRobotState: return "stale robot state";
    case Fault::BadFrame: return "bad frame";
  }
  return "?";
}

void validate(const MonitorConfig& c) {
  check(finite(c.intrinsics.fx) && c.intrinsics.fx > 0, "intrinsics.fx", c.intrinsics.fx, "must be finite and > 0 px");
  check(finite(c.intrinsics.fy) && c.intrinsics.fy > 0, "intrinsics.fy", c.intrinsics.fy, "must be finite and > 0 px");
  check(finite(c.intrinsics.cx), "intrinsics.cx", c.intrinsics.cx, "must be finite");
  check(finite(c.intrinsics.cy), "intrinsics.cy", c.intrinsics.cy, "must be finite");
  double ortho = 0;
  for (int i = 0; i < 3; ++i) {
    check(finite(c.camera_to_base.p[i]), "camera_to_base.p", c.camera_to_base.p[i], "must be finite");
    for (int j = 0; j < 3; ++j) {
      double s = 0;
      for (int k = 0; k < 3; ++k) s += c.camera_to_base.R[i][k] * c.camera_to_base.R[j][k];
      ortho = std::max(ortho, std::abs(s - (i == j ? 1.0 : 0.0)));
    }
  }
  check(ortho < 1e-6, "camera_to_base.R", ortho, "must be a rotation (|R R^T - I| < 1e-6)");
  check(c.width > 0 && c.width <= 4096, "width", c.width, "must be in [1, 4096] px");
  check(c.height > 0 && c.height <= 4096, "height", c.height, "must be in [1, 4096] px");
  check(finite(c.tool_radius) && c.tool_radius >= 0, "tool_radius", c.tool_radius, "must be finite and >= 0 m");
  for (int i = 0; i < 6; ++i) check(finite(c.tcp[i]), "tcp", c.tcp[i], "must be finite");
  const Separation sep(c.separation);   // throws with the separation.* field
  validate(c.sensor);
  const FilterParams& f = c.filter;
  check(finite(f.foreground_margin) && f.foreground_margin >= 0, "filter.foreground_margin", f.foreground_margin, "must be finite and >= 0 m");
  check(finite(f.noise_sigmas) && f.noise_sigmas >= 0, "filter.noise_sigmas", f.noise_sigmas, "must be finite and >= 0");
  const double sp0 = sep.protective_distance(0, 0, kInf);
  check(finite(f.self_filter_margin) && f.self_filter_margin >= 0 && f.self_filter_margin < sp0, "filter.self_filter_margin",
        f.self_filter_margin, "must be >= 0 and below the protective distance at rest (a person nearer than the margin is taken for the arm)");
  check(f.cell_size >= 1 && f.cell_size <= 32 && c.width % f.cell_size == 0 && c.height % f.cell_size == 0, "filter.cell_size",
        f.cell_size, "must be in [1, 32] and divide width and height");
  check(f.min_cell_pixels >= 1 && f.min_cell_pixels <= f.cell_size * f.cell_size, "filter.min_cell_pixels", f.min_cell_pixels,
        "must be in [1, cell_size^2]");
  check(finite(f.min_range) && f.min_range > 0, "filter.min_range", f.min_range, "must be finite and > 0 m");
  check(finite(f.max_range) && f.max_range > f.min_range && f.max_range <= 20, "filter.max_range", f.max_range,
        "must be above filter.min_range and at most 20 m");
  check(f.background_min_frames >= 1 && f.background_min_frames <= 60000, "filter.background_min_frames", f.background_min_frames,
        "must be in [1, 60000]");
  const Box& b = c.monitored_space;
  const bool unset = b.x_min == 0 && b.x_max == 0 && b.y_min == 0 && b.y_max == 0 && b.z_min == 0 && b.z_max == 0;
  if (!unset) {
    check(finite(b.x_min) && finite(b.x_max) && b.x_max > b.x_min, "monitored_space.x_max", b.x_max,
          "must be finite and above monitored_space.x_min (all 0: not watched)");
    check(finite(b.y_min) && finite(b.y_max) && b.y_max > b.y_min, "monitored_space.y_max", b.y_max,
          "must be finite and above monitored_space.y_min (all 0: not watched)");
    check(finite(b.z_min) && finite(b.z_max) && b.z_max > b.z_min, "monitored_space.z_max", b.z_max,
          "must be finite and above monitored_space.z_min (all 0: not watched)");
    check(b.x_max - b.x_min <= 50 && b.y_max - b.y_min <= 50 && b.z_max - b.z_min <= 50, "monitored_space size",
          std::max({b.x_max - b.x_min, b.y_max - b.y_min, b.z_max - b.z_min}), "must be at most 50 m on a side");
  }
  const ZoneParams& z = c.zones;
  check(finite(z.hysteresis) && z.hysteresis >= 0, "zones.hysteresis", z.hysteresis, "must be finite and >= 0 m");
  check(finite(z.dwell) && z.dwell >= 0, "zones.dwell", z.dwell, "must be finite and >= 0 s");
  check(finite(z.ramp_rate) && z.ramp_rate > 0, "zones.ramp_rate", z.ramp_rate, "must be finite and > 0 per s");
  check(finite(z.overspeed_tolerance) && z.overspeed_tolerance >= 0, "zones.overspeed_tolerance", z.overspeed_tolerance,
        "must be finite and >= 0 m/s");
  const FaultParams& fp = c.faults;
  check(finite(fp.frame_period) && fp.frame_period > 0, "faults.frame_period", fp.frame_period, "must be finite and > 0 s");
  check(finite(fp.max_missed_periods) && fp.max_missed_periods >= 1, "faults.max_missed_periods", fp.max_missed_periods, "must be >= 1");
  check(finite(fp.min_valid_fraction) && fp.min_valid_fraction >= 0 && fp.min_valid_fraction <= 1, "faults.min_valid_fraction",
        fp.min_valid_fraction, "must be in [0, 1]");
  check(finite(fp.processing_deadline) && fp.processing_deadline > 0, "faults.processing_deadline", fp.processing_deadline,
        "must be finite and > 0 s");
  check(finite(fp.robot_state_max_age) && fp.robot_state_max_age > 0, "faults.robot_state_max_age", fp.robot_state_max_age,
        "must be finite and > 0 s");
}

static MonitorConfig normalised(MonitorConfig c) {
  c.sensor.unit = c.unit;
  return c;
}

SafetyMonitor::SafetyMonitor(const MonitorConfig& config, std::int64_t now_ns)
    : cfg_((validate(config), normalised(config))), sep_(cfg_.separation), arm_(&ur::arm(cfg_.model)) {
  n_capsules_ = cfg_.tool_radius > 0 ? 9 : 8;
  const int W = cfg_.width, H = cfg_.height, N = W * H, cs = cfg_.filter.cell_size;
  cells_x_ = W / cs;
  cells_y_ = H / cs;
  ray_x_.resize(W);
  ray_y_.resize(H);
  for (int u = 0; u < W; ++u) ray_x_[u] = static_cast<float>((u - cfg_.intrinsics.cx) / cfg_.intrinsics.fx);
  for (int v = 0; v < H; ++v) ray_y_[v] = static_cast<float>((v - cfg_.intrinsics.cy) / cfg_.intrinsics.fy);
  threshold_.assign(N, 0);
  far_.assign(N, static_cast<float>(cfg_.filter.max_range));
  bg_sum_.assign(N, 0.f);
  bg_count_.assign(N, 0);
  bg_max_.assign(N, 0.f);
  cells_.assign(static_cast<std::size_t>(cells_x_) * cells_y_, Cell{0, 0, 0});
  labels_.assign(N, 0);
  z_lut_.assign(65536, 0.f);
  for (int v = 0; v < 65536; ++v) {
    const double z = to_metres(static_cast<std::uint16_t>(v), cfg_.unit);
    if (z <= 0) continue;   // no reading
    z_lut_[v] = (z >= cfg_.filter.min_range && z <= cfg_.filter.max_range) ? static_cast<float>(z) : -1.f;
  }
  restart(now_ns);
}

void SafetyMonitor::arm_capsules(const ur::Vec6& q, std::array<Capsule, 9>& out) const noexcept {
  const auto links = ur::link_capsules(*arm_, q);
  for (int i = 0; i < ur::kLinkCapsules; ++i) out[i] = links[i];
  out[8] = cfg_.tool_radius > 0 ? ur::tool_capsule(*arm_, q, cfg_.tcp, cfg_.tool_radius) : Capsule{};
}

std::int64_t SafetyMonitor::clock_now() const noexcept { return clock_ ? clock_(clock_ctx_) : monotonic_ns(); }

bool SafetyMonitor::frame_ok(const DepthImageView& f) const noexcept {
  return f.data != nullptr && f.width == cfg_.width && f.height == cfg_.height && f.unit == cfg_.unit;
}

bool SafetyMonitor::robot_fresh(const RobotState& r, std::int64_t now_ns) const noexcept {
  if (!r.valid) return false;
  for (double x : r.q)
    if (!std::isfinite(x)) return false;
  for (double x : r.qd)
    if (!std::isfinite(x)) return false;
  return static_cast<double>(now_ns - r.stamp_ns) * 1e-9 <= cfg_.faults.robot_state_max_age;
}

void SafetyMonitor::reset_background() noexcept {
  std::fill(bg_sum_.begin(), bg_sum_.end(), 0.f);
  std::fill(bg_count_.begin(), bg_count_.end(), std::uint16_t{0});
  std::fill(bg_max_.begin(), bg_max_.end(), 0.f);
  std::fill(threshold_.begin(), threshold_.end(), std::uint16_t{0});
  std::fill(far_.begin(), far_.end(), static_cast<float>(cfg_.filter.max_range));
  bg_frames_ = 0;
  bg_ready_ = false;
  static_cells_.clear();
  bg_coverage_ = 0;
  bg_arm_fraction_ = 0;
}

namespace {
struct SelfFilter {
  std::array<Capsule, 9> caps{};
  int n = 8;
  Vec3 lo{}, hi{};
  double m0 = 0, c1 = 0, c2 = 0;   // margin(z) = m0 + c1 z + c2 z^2

  void setup(int count, double max_margin) {
    n = count;
    lo = {kInf, kInf, kInf};
    hi = {-kInf, -kInf, -kInf};
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k) {
        const double r = caps[i].radius + max_margin;
        lo[k] = std::min(lo[k], std::min(caps[i].a[k], caps[i].b[k]) - r);
        hi[k] = std::max(hi[k], std::max(caps[i].a[k], caps[i].b[k]) + r);
      }
  }
  bool is_arm(const Vec3& p, double z) const {
    if (p[0] < lo[0] || p[0] > hi[0] || p[1] < lo[1] || p[1] > hi[1] || p[2] < lo[2] || p[2] > hi[2]) return false;
    const double m = m0 + (c1 + c2 * z) * z;
    for (int i = 0; i < n; ++i) {
      const double r = caps[i].radius + m;
      if (point_segment_sq(p, caps[i].a, caps[i].b) < r * r) return true;
    }
    return false;
  }
};
}  // namespace

bool SafetyMonitor::add_background_frame(const DepthImageView& frame, const RobotState& robot) noexcept {
  if (!frame_ok(frame)) return false;
  SelfFilter sf;
  arm_capsules(robot.q, sf.caps);
  const double fmin = std::min(cfg_.intrinsics.fx, cfg_.intrinsics.fy);
  sf.m0 = cfg_.filter.self_filter_margin;
  sf.c1 = 0.71 / fmin;
  sf.c2 = cfg_.filter.noise_sigmas * kNoiseCoefficient + 0.5 * depth_resolution(1.0, cfg_.unit);
  const double zmax = cfg_.filter.max_range;
  sf.setup(n_capsules_, sf.m0 + (sf.c1 + sf.c2 * zmax) * zmax);
  const auto& R = cfg_.camera_to_base.R;
  const Vec3& t = cfg_.camera_to_base.p;
  const int W = cfg_.width, H = cfg_.height;
  for (int v = 0; v < H; ++v) {
    const double ry = ray_y_[v];
    const Vec3 row{R[0][1] * ry + R[0][2], R[1][1] * ry + R[1][2], R[2][1] * ry + R[2][2]};
    for (int u = 0; u < W; ++u) {
      const int i = v * W + u;
      const float z = z_lut_[frame.data[i]];
      if (z <= 0) continue;
      bg_max_[i] = std::max(bg_max_[i], z);
      const double rx = ray_x_[u];
      const Vec3 p{t[0] + z * (R[0][0] * rx + row[0]), t[1] + z * (R[1][0] * rx + row[1]), t[2] + z * (R[2][0] * rx + row[2])};
      if (sf.is_arm(p, z)) continue;
      bg_sum_[i] += z;
      if (bg_count_[i] < 65535) ++bg_count_[i];
    }
  }
  ++bg_frames_;
  return true;
}

bool SafetyMonitor::add_empty_frame(const DepthImageView& frame) noexcept {
  if (!frame_ok(frame)) return false;
  const int N = cfg_.width * cfg_.height;
  for (int i = 0; i < N; ++i) {
    const float z = z_lut_[frame.data[i]];
    if (z <= 0) continue;
    bg_max_[i] = std::max(bg_max_[i], z);
    bg_sum_[i] += z;
    if (bg_count_[i] < 65535) ++bg_count_[i];
  }
  ++bg_frames_;
  return true;
}

int SafetyMonitor::robot_base_points(const DepthImageView& frame) const noexcept {
  if (!frame_ok(frame)) return 0;
  std::array<Capsule, 9> caps{};
  arm_capsules(ur::Vec6{}, caps);   // capsule 0, the base, is the same at every joint position
  const Capsule& base = caps[0];
  const auto& R = cfg_.camera_to_base.R;
  const Vec3& t = cfg_.camera_to_base.p;
  const int W = cfg_.width, H = cfg_.height;
  int n = 0;
  for (int v = 0; v < H; ++v) {
    const double ry = ray_y_[v];
    const Vec3 row{R[0][1] * ry + R[0][2], R[1][1] * ry + R[1][2], R[2][1] * ry + R[2][2]};
    for (int u = 0; u < W; ++u) {
      const float z = z_lut_[frame.data[v * W + u]];
      if (z <= 0) continue;
      const double rx = ray_x_[u];
      const Vec3 p{t[0] + z * (R[0][0] * rx + row[0]), t[1] + z * (R[1][0] * rx + row[1]), t[2] + z * (R[2][0] * rx + row[2])};
      const double tol = cfg_.filter.noise_sigmas * depth_noise_sigma(z) + depth_resolution(z, cfg_.unit);
      if (p[2] < std::min(base.a[2], base.b[2]) + tol + 0.02) continue;   // the mounting plane (the floor)
      const double r = base.radius + tol;
      if (point_segment_sq(p, base.a, base.b) < r * r) ++n;
    }
  }
  return n;
}

void SafetyMonitor::finish_background() {
  if (bg_frames_ == 0) throw std::invalid_argument("background: no frame was added (add_background_frame before finish_background)");
  const int N = cfg_.width * cfg_.height;
  int known = 0, arm_only = 0;
  const FilterParams& f = cfg_.filter;
  for (int i = 0; i < N; ++i) {
    const bool away = bg_count_[i] >= f.background_min_frames;
    if (away || bg_max_[i] > 0) {
      const double z = away ? bg_sum_[i] / bg_count_[i] : bg_max_[i];
      if (!away) ++arm_only;
      const double margin = f.foreground_margin + f.noise_sigmas * depth_noise_sigma(z) + depth_resolution(z, cfg_.unit);
      threshold_[i] = code_threshold(z - margin, cfg_.unit);
      far_[i] = static_cast<float>(z);
      ++known;
    } else {
      threshold_[i] = code_threshold(f.max_range, cfg_.unit);
      far_[i] = static_cast<float>(f.max_range);
    }
  }
  bg_coverage_ = static_cast<double>(known) / N;
  bg_arm_fraction_ = static_cast<double>(arm_only) / N;
  build_static_cells();
  bg_ready_ = true;
}

// Unobserved space: per pixel whose background is known away from the arm, the part of its ray inside
// monitored_space from just behind the background (its farthest reading + the foreground margin: the surface itself,
// within its noise, is seen) to where the ray leaves the box; grouped in cell_size^2 cells like the
// foreground (the cell's centre ray from the nearest start to the farthest end, at least min_cell_pixels).
// Pixels that were only ever seen next to / on the arm (its base) are the arm's shadow, not counted here;
// pixels that never gave a reading (far_ = max_range) start at max_range.
void SafetyMonitor::build_static_cells() {
  static_cells_.clear();
  const Box& box = cfg_.monitored_space;
  if (box.empty()) return;
  const int W = cfg_.width, H = cfg_.height, cs = cfg_.filter.cell_size;
  const FilterParams& f = cfg_.filter;
  const auto& R = cfg_.camera_to_base.R;
  const Vec3& t = cfg_.camera_to_base.p;
  std::vector<Cell> acc(static_cast<std::size_t>(cells_x_) * cells_y_, Cell{std::numeric_limits<float>::infinity(), 0.f, 0});
  for (int v = 0; v < H; ++v) {
    const double ry = ray_y_[v];
    for (int u = 0; u < W; ++u) {
      const int i = v * W + u;
      if (bg_count_[i] < f.background_min_frames) continue;   // unknown, or only next to / on the arm
      const double rx = ray_x_[u];
      const Vec3 d{R[0][0] * rx + R[0][1] * ry + R[0][2], R[1][0] * rx + R[1][1] * ry + R[1][2], R[2][0] * rx + R[2][1] * ry + R[2][2]};
      double zin = 0, zout = 0;
      if (!ray_box(t, d, box, zin, zout)) continue;
      // From the farthest reading any learning frame gave: the space before it was seen (empty) at least once, so
      // an arm edge point that escaped the self-filter in one frame and pulled the mean nearer makes no phantom
      // surface with a shadow (static furniture gives the same reading in every frame: farthest = mean + noise).
      const double zb = std::max(static_cast<double>(far_[i]), static_cast<double>(bg_max_[i]));
      const double start = std::max(zin, zb + f.foreground_margin + f.noise_sigmas * depth_noise_sigma(zb) + depth_resolution(zb, cfg_.unit));
      if (!(zout > start)) continue;
      Cell& c = acc[static_cast<std::size_t>(v / cs) * cells_x_ + u / cs];
      c.z_near = std::min(c.z_near, static_cast<float>(start));
      c.z_far = std::max(c.z_far, static_cast<float>(zout));
      ++c.count;
    }
  }
  const double fmin = std::min(cfg_.intrinsics.fx, cfg_.intrinsics.fy);
  const double half_diag = cs / std::sqrt(2.0) / fmin;
  for (int cy = 0; cy < cells_y_; ++cy) {
    const double ry = (cy * cs + 0.5 * (cs - 1) - cfg_.intrinsics.cy) / cfg_.intrinsics.fy;
    for (int cx = 0; cx < cells_x_; ++cx) {
      const Cell& c = acc[static_cast<std::size_t>(cy) * cells_x_ + cx];
      if (c.count < f.min_cell_pixels) continue;
      const double rx = (cx * cs + 0.5 * (cs - 1) - cfg_.intrinsics.cx) / cfg_.intrinsics.fx;
      const Vec3 dir{R[0][0] * rx + R[0][1] * ry + R[0][2], R[1][0] * rx + R[1][1] * ry + R[1][2], R[2][0] * rx + R[2][1] * ry + R[2][2]};
      StaticCell sc;
      sc.near = add(t, mul(dir, c.z_near));
      sc.far = add(t, mul(dir, c.z_far));
      sc.z_d = sensor_uncertainty(cfg_.sensor, c.z_near, half_diag * c.z_far);
      static_cells_.push_back(sc);
    }
  }
  // Nearest the shoulder first: the per-frame loop then finds the limiting cell early and prunes the rest by the
  // arm's bounding sphere.
  const Vec3 shoulder{0, 0, arm_->dh.d[0]};
  std::sort(static_cells_.begin(), static_cells_.end(), [&](const StaticCell& a, const StaticCell& b) {
    return point_segment_sq(shoulder, a.near, a.far) < point_segment_sq(shoulder, b.near, b.far);
  });
}

UnobservedReport SafetyMonitor::unobserved_report(const ur::Vec6& q) const noexcept {
  UnobservedReport r;
  r.watched = !cfg_.monitored_space.empty();
  if (!r.watched) return r;
  if (!bg_ready_) {
    std::snprintf(r.text, sizeof r.text, "unobserved space: no background model yet");
    return r;
  }
  r.cells = static_cast<int>(static_cells_.size());
  std::array<Capsule, 9> caps{};
  arm_capsules(q, caps);
  const Vec3 shoulder{0, 0, arm_->dh.d[0]};
  const double fmin = std::min(cfg_.intrinsics.fx, cfg_.intrinsics.fy);
  const double cs = cfg_.filter.cell_size;
  double best_eff = kInf;
  for (const StaticCell& c : static_cells_) {
    const Vec3 seg = sub(c.far, c.near);
    const double len = std::sqrt(dot(seg, seg));
    const double zc = 0.5 * (std::sqrt(dot(sub(c.near, cfg_.camera_to_base.p), sub(c.near, cfg_.camera_to_base.p))) +
                             std::sqrt(dot(sub(c.far, cfg_.camera_to_base.p), sub(c.far, cfg_.camera_to_base.p))));
    const double side = cs * zc / fmin;
    r.volume += len * side * side;
    r.distance_to_reach = std::min(r.distance_to_reach, std::max(0.0, std::sqrt(point_segment_sq(shoulder, c.near, c.far)) - arm_->reach));
    for (int k = 0; k < n_capsules_; ++k) {
      double s = 0, tt = 0;
      const double dd = std::sqrt(segment_segment_sq(c.near, c.far, caps[k].a, caps[k].b, s, tt)) - caps[k].radius;
      if (dd - c.z_d < best_eff) {
        best_eff = dd - c.z_d;
        r.distance_to_arm = dd;
        r.sensor_uncertainty = c.z_d;
        r.point = add(c.near, mul(seg, s));
        r.capsule = k;
      }
    }
  }
  if (r.cells == 0) {
    std::snprintf(r.text, sizeof r.text, "unobserved space: none in the monitored space (every ray's background is its boundary)");
    return r;
  }
  r.protective_distance = sep_.protective_distance(cfg_.separation.robot_max_speed, r.sensor_uncertainty, r.distance_to_arm);
  r.max_speed = sep_.max_speed(r.distance_to_arm, r.sensor_uncertainty);
  r.within_protective = r.distance_to_arm <= r.protective_distance;
  std::snprintf(r.text, sizeof r.text,
                "unobserved space behind the background: %d cells (%.2f m^3) in the monitored space, nearest %.3f m from the arm's %s "
                "at (%.2f, %.2f, %.2f) (S_p at %.2f m/s: %.3f m, Z_d %.3f m; v_max there %.3f m/s), %.3f m from its reach%s",
                r.cells, r.volume, r.distance_to_arm, r.capsule >= 0 && r.capsule < 8 ? ur::capsule_name(r.capsule) : "tool",
                r.point[0], r.point[1], r.point[2], cfg_.separation.robot_max_speed, r.protective_distance, r.sensor_uncertainty,
                r.max_speed, r.distance_to_reach,
                r.within_protective ? ": WITHIN the protective distance, the arm will be slowed or stopped: move the camera (or add one) "
                                      "so that the space is seen"
                                    : "");
  return r;
}

void SafetyMonitor::restart(std::int64_t now_ns) noexcept {
  fault_ = Fault::None;
  zone_ = Zone::Stop;
  scale_ = 0;
  up_since_ns_ = -1;
  last_fresh_ns_ = now_ns;
  last_decision_ns_ = now_ns;
  any_frame_ = false;
  have_geometry_ = false;
  geom_ = Geometry{};
  v_r_ = 0;
  out_ = SafetyResult{};
  out_.stamp_ns = now_ns;
  std::snprintf(out_.reason_text, sizeof out_.reason_text, "waiting for the first frame");
}

void SafetyMonitor::latch(Fault fault, std::int64_t now_ns, double value, double limit) noexcept {
  if (fault_ != Fault::None) return;
  fault_ = fault;
  zone_ = Zone::Stop;
  scale_ = 0;
  up_since_ns_ = -1;
  out_.stamp_ns = now_ns;
  out_.fault = fault;
  out_.zone = Zone::Stop;
  out_.speed_scale = 0;
  out_.max_speed = 0;
  out_.sensor_ok = false;
  out_.reason = Reason::Fault;
  switch (fault) {
    case Fault::NoFrame:
      std::snprintf(out_.reason_text, sizeof out_.reason_text, "fault: no fresh valid frame for %.3f s (limit %.3f s); restart required",
                    value, limit);
      break;
    case Fault::InvalidPixels:
      std::snprintf(out_.reason_text, sizeof out_.reason_text,
                    "fault: only %.1f %% of the pixels valid (limit %.1f %%); restart required", value * 100, limit * 100);
      break;
    case Fault::Deadline:
      std::snprintf(out_.reason_text, sizeof out_.reason_text, "fault: processing took %.2f ms (deadline %.2f ms); restart required",
                    value * 1e3, limit * 1e3);
      break;
    case Fault::StaleRobotState:
      std::snprintf(out_.reason_text, sizeof out_.reason_text,
                    "fault: robot state %.3f s old or missing (limit %.3f s); restart required", value, limit);
      break;
    case Fault::BadFrame:
      std::snprintf(out_.reason_text, sizeof out_.reason_text, "fault: frame of the wrong size, unit or without data; restart required");
      break;
    case Fault::None: break;
  }
}

Zone SafetyMonitor::zone_for(double d, double z_d, double v_r) const noexcept {
  if (!(d < kInf)) return Zone::Clear;
  const double vmax = sep_.max_speed(d, z_d);
  if (vmax <= 0) return Zone::Stop;
  if (v_r > vmax + cfg_.zones.overspeed_tolerance) return Zone::Stop;
  if (vmax < cfg_.separation.robot_max_speed) return Zone::Slow;
  return Zone::Clear;
}

double SafetyMonitor::robot_speed_toward(const RobotState& robot, const Vec3& u, bool any) const noexcept {
  constexpr double h = 1e-3;
  ur::Vec6 q2 = robot.q;
  for (int j = 0; j < 6; ++j) q2[j] += robot.qd[j] * h;
  std::array<Capsule, 9> c0{}, c1{};
  arm_capsules(robot.q, c0);
  arm_capsules(q2, c1);
  double best = 0;
  for (int i = 0; i < n_capsules_; ++i) {
    const Vec3 va = mul(sub(c1[i].a, c0[i].a), 1 / h), vb = mul(sub(c1[i].b, c0[i].b), 1 / h);
    if (any) {
      best = std::max(best, std::max(std::sqrt(dot(va, va)), std::sqrt(dot(vb, vb))));
    } else {
      best = std::max(best, std::max(dot(va, u), dot(vb, u)));
    }
  }
  return best;
}

void SafetyMonitor::decide(std::int64_t now_ns) noexcept {
  const double dt = std::max(0.0, static_cast<double>(now_ns - last_decision_ns_) * 1e-9);
  last_decision_ns_ = now_ns;
  out_.stamp_ns = now_ns;
  if (fault_ != Fault::None) {
    out_.zone = Zone::Stop;
    out_.speed_scale = 0;
    out_.reason = Reason::Fault;
    out_.fault = fault_;
    out_.sensor_ok = false;
    return;
  }
  out_.fault = Fault::None;
  if (!any_frame_) {
    zone_ = Zone::Stop;
    scale_ = 0;
    out_.zone = Zone::Stop;
    out_.speed_scale = 0;
    out_.sensor_ok = false;
    out_.reason = bg_ready_ ? Reason::WaitingForFrame : Reason::NoBackground;
    std::snprintf(out_.reason_text, sizeof out_.reason_text, "%s",
                  bg_ready_ ? "waiting for the first frame" : "no background model yet");
    return;
  }
  const double d = geom_.distance, zd = geom_.z_d;
  const double vmax = sep_.max_speed(d, zd);
  const Zone raw = zone_for(d, zd, v_r_);
  const Zone up = zone_for(d - cfg_.zones.hysteresis, zd, v_r_);
  bool dwelling = false;
  if (raw > zone_) {
    zone_ = raw;
    up_since_ns_ = -1;
  } else if (up < zone_) {
    if (up_since_ns_ < 0) up_since_ns_ = now_ns;
    if (static_cast<double>(now_ns - up_since_ns_) * 1e-9 >= cfg_.zones.dwell) {
      zone_ = up;
      up_since_ns_ = -1;
    } else {
      dwelling = true;
    }
  } else {
    up_since_ns_ = -1;
  }
  const double target = zone_ == Zone::Stop ? 0.0 : vmax / cfg_.separation.robot_max_speed;
  if (target <= scale_) scale_ = target;
  else scale_ = std::min(target, scale_ + cfg_.zones.ramp_rate * dt);
  const bool ramping = scale_ < target;

  out_.min_distance = d;
  out_.sensor_uncertainty = zd;
  out_.robot_speed = v_r_;
  out_.person_speed = sep_.person_speed(d);
  out_.protective_distance = sep_.protective_distance(v_r_, zd, d);
  out_.max_speed = vmax;
  out_.zone = zone_;
  out_.speed_scale = scale_;
  out_.sensor_ok = true;
  out_.closest_occluded = geom_.occluded;
  out_.closest_unobserved = geom_.unobserved;
  out_.closest_point = geom_.point;
  out_.closest_arm_point = geom_.arm_point;
  out_.closest_capsule = geom_.capsule;
  if (!(d < kInf)) {
    out_.reason = dwelling ? Reason::Dwell : ramping ? Reason::Ramp : Reason::Clear;
    std::snprintf(out_.reason_text, sizeof out_.reason_text, "nobody seen%s", dwelling ? ", dwell before leaving the zone" : ramping ? ", ramping up" : "");
    return;
  }
  out_.reason = dwelling ? Reason::Dwell
                : ramping ? Reason::Ramp
                : geom_.unobserved ? Reason::Unobserved
                : geom_.occluded ? Reason::Occluded : Reason::Person;
  std::snprintf(out_.reason_text, sizeof out_.reason_text, "%s at %.2f m (S_p %.2f m, Z_d %.3f m, v_r %.2f m/s, v_max %.2f m/s)%s",
                geom_.unobserved ? "unobserved space behind furniture" : geom_.occluded ? "hidden space behind a person" : "person", d, out_.protective_distance, zd, v_r_, vmax,
                dwelling ? ", dwell before leaving the zone" : ramping ? ", ramping up" : "");
}

const SafetyResult& SafetyMonitor::tick(const RobotState& robot, std::int64_t now_ns) noexcept {
  if (fault_ == Fault::None) {
    const double since = static_cast<double>(now_ns - last_fresh_ns_) * 1e-9;
    const double timeout = cfg_.faults.max_missed_periods * cfg_.faults.frame_period;
    if (since > timeout) {
      latch(Fault::NoFrame, now_ns, since, timeout);
    } else if (any_frame_ && !robot_fresh(robot, now_ns)) {
      latch(Fault::StaleRobotState, now_ns, robot.valid ? static_cast<double>(now_ns - robot.stamp_ns) * 1e-9 : kInf,
            cfg_.faults.robot_state_max_age);
    } else if (any_frame_) {
      const bool found = geom_.distance < kInf;
      Vec3 u{};
      double len = 0;
      if (found) {
        u = sub(geom_.point, geom_.arm_point);
        len = std::sqrt(dot(u, u));
        if (len > 1e-9) u = mul(u, 1 / len);
      }
      v_r_ = robot_speed_toward(robot, u, !found || len <= 1e-9);
    }
  }
  decide(now_ns);
  return out_;
}

const SafetyResult& SafetyMonitor::process(const DepthImageView& frame, const RobotState& robot, std::int64_t now_ns) noexcept {
  const std::int64_t t0 = clock_now();
  if (fault_ != Fault::None) {
    decide(now_ns);
    return out_;
  }
  if (!frame_ok(frame)) {
    latch(Fault::BadFrame, now_ns, 0, 0);
    decide(now_ns);
    return out_;
  }
  const double timeout = cfg_.faults.max_missed_periods * cfg_.faults.frame_period;
  if ((any_frame_ && frame.seq <= last_seq_) || static_cast<double>(now_ns - frame.stamp_ns) * 1e-9 > timeout)
    return tick(robot, now_ns);   // not fresh
  if (!robot_fresh(robot, now_ns)) {
    latch(Fault::StaleRobotState, now_ns, robot.valid ? static_cast<double>(now_ns - robot.stamp_ns) * 1e-9 : kInf,
          cfg_.faults.robot_state_max_age);
    decide(now_ns);
    return out_;
  }
  out_.frame_seq = frame.seq;
  out_.frame_stamp_ns = frame.stamp_ns;
  if (!bg_ready_) {
    last_fresh_ns_ = now_ns;
    last_seq_ = frame.seq;
    decide(now_ns);
    return out_;
  }

  const int W = cfg_.width, H = cfg_.height, N = W * H, cs = cfg_.filter.cell_size;
  const FilterParams& fp = cfg_.filter;
  SelfFilter sf;
  arm_capsules(robot.q, sf.caps);
  const double fmin = std::min(cfg_.intrinsics.fx, cfg_.intrinsics.fy);
  sf.m0 = fp.self_filter_margin;
  sf.c1 = 0.71 / fmin;
  sf.c2 = fp.noise_sigmas * kNoiseCoefficient + 0.5 * depth_resolution(1.0, cfg_.unit);
  sf.setup(n_capsules_, sf.m0 + (sf.c1 + sf.c2 * fp.max_range) * fp.max_range);
  for (Cell& c : cells_) c = Cell{std::numeric_limits<float>::infinity(), 0.f, 0};
  std::memset(labels_.data(), 0, labels_.size());

  const auto& R = cfg_.camera_to_base.R;
  const Vec3& t = cfg_.camera_to_base.p;
  int valid = 0, fg = 0, armpx = 0;
  for (int v = 0; v < H; ++v) {
    const double ry = ray_y_[v];
    const Vec3 row{R[0][1] * ry + R[0][2], R[1][1] * ry + R[1][2], R[2][1] * ry + R[2][2]};
    const std::uint16_t* in = frame.data + static_cast<std::ptrdiff_t>(v) * W;
    const std::uint16_t* thr = threshold_.data() + static_cast<std::ptrdiff_t>(v) * W;
    Cell* crow = cells_.data() + static_cast<std::ptrdiff_t>(v / cs) * cells_x_;
    for (int u = 0; u < W; ++u) {
      const std::uint16_t val = in[u];
      const float z = z_lut_[val];
      if (z == 0.f) continue;
      ++valid;
      if (z < 0.f || val >= thr[u]) continue;
      ++fg;
      const double rx = ray_x_[u];
      const Vec3 p{t[0] + z * (R[0][0] * rx + row[0]), t[1] + z * (R[1][0] * rx + row[1]), t[2] + z * (R[2][0] * rx + row[2])};
      const int i = v * W + u;
      if (sf.is_arm(p, z)) {
        ++armpx;
        labels_[i] = 2;
        continue;
      }
      labels_[i] = 1;
      Cell& c = crow[u / cs];
      c.z_near = std::min(c.z_near, z);
      c.z_far = std::max(c.z_far, fp.occlusion ? std::max(far_[i], z) : z);
      ++c.count;
    }
  }
  out_.valid_fraction = static_cast<double>(valid) / N;
  out_.foreground_pixels = fg;
  out_.arm_pixels = armpx;
  last_fresh_ns_ = now_ns;
  last_seq_ = frame.seq;
  any_frame_ = true;
  if (out_.valid_fraction < cfg_.faults.min_valid_fraction) {
    latch(Fault::InvalidPixels, now_ns, out_.valid_fraction, cfg_.faults.min_valid_fraction);
    decide(now_ns);
    return out_;
  }

  // Bounding sphere of the arm for pruning.
  Vec3 centre = mul(add(sf.lo, sf.hi), 0.5);
  double bound = 0;
  for (int k = 0; k < n_capsules_; ++k) {
    bound = std::max(bound, std::sqrt(dot(sub(sf.caps[k].a, centre), sub(sf.caps[k].a, centre))) + sf.caps[k].radius);
    bound = std::max(bound, std::sqrt(dot(sub(sf.caps[k].b, centre), sub(sf.caps[k].b, centre))) + sf.caps[k].radius);
  }

  Geometry best{};
  double best_vmax = kInf;
  int occupied = 0;
  const double half_diag = cs / std::sqrt(2.0) / fmin;
  for (int cy = 0; cy < cells_y_; ++cy) {
    const double ry = (cy * cs + 0.5 * (cs - 1) - cfg_.intrinsics.cy) / cfg_.intrinsics.fy;
    for (int cx = 0; cx < cells_x_; ++cx) {
      const Cell& c = cells_[static_cast<std::size_t>(cy) * cells_x_ + cx];
      if (c.count < fp.min_cell_pixels) continue;
      ++occupied;
      const double rx = (cx * cs + 0.5 * (cs - 1) - cfg_.intrinsics.cx) / cfg_.intrinsics.fx;
      const Vec3 dir{R[0][0] * rx + R[0][1] * ry + R[0][2], R[1][0] * rx + R[1][1] * ry + R[1][2], R[2][0] * rx + R[2][1] * ry + R[2][2]};
      const Vec3 pn = add(t, mul(dir, c.z_near));
      const Vec3 pf = add(t, mul(dir, c.z_far));
      const double zd = sensor_uncertainty(cfg_.sensor, c.z_near, half_diag * c.z_far);
      // Lower bound on this cell's distance: its segment to the arm's bounding sphere.
      const double lb = std::sqrt(point_segment_sq(centre, pn, pf)) - bound;
      // Beyond reach_distance v_max grows with distance - Z_d, so such a cell cannot limit more; once some cell
      // gives v_max 0, a cell can only win with a smaller distance - Z_d.
      if (lb - zd > best.effective && (lb > cfg_.separation.reach_distance || best_vmax <= 0)) continue;
      double cell_d = kInf, s_best = 0, t_best = 0;
      int k_best = -1;
      for (int k = 0; k < n_capsules_; ++k) {
        double s = 0, tt = 0;
        const double dd = std::sqrt(segment_segment_sq(pn, pf, sf.caps[k].a, sf.caps[k].b, s, tt)) - sf.caps[k].radius;
        if (dd < cell_d) {
          cell_d = dd;
          s_best = s;
          t_best = tt;
          k_best = k;
        }
      }
      const double vmax = sep_.max_speed(cell_d, zd);
      const double eff = cell_d - zd;
      if (vmax < best_vmax || (vmax == best_vmax && eff < best.effective)) {
        best_vmax = vmax;
        best.distance = cell_d;
        best.z_d = zd;
        best.effective = eff;
        best.capsule = k_best;
        best.point = add(pn, mul(sub(pf, pn), s_best));
        best.arm_point = add(sf.caps[k_best].a, mul(sub(sf.caps[k_best].b, sf.caps[k_best].a), t_best));
        best.occluded = s_best > 1e-9 && c.z_far > c.z_near;
        best.unobserved = false;
      }
    }
  }
  // Unobserved space behind the background (precomputed): the same distance test, decided like a cell.
  for (const StaticCell& c : static_cells_) {
    const double lb = std::sqrt(point_segment_sq(centre, c.near, c.far)) - bound;
    if (lb - c.z_d > best.effective && (lb > cfg_.separation.reach_distance || best_vmax <= 0)) continue;
    double cell_d = kInf, s_best = 0, t_best = 0;
    int k_best = -1;
    for (int k = 0; k < n_capsules_; ++k) {
      double s = 0, tt = 0;
      const double dd = std::sqrt(segment_segment_sq(c.near, c.far, sf.caps[k].a, sf.caps[k].b, s, tt)) - sf.caps[k].radius;
      if (dd < cell_d) {
        cell_d = dd;
        s_best = s;
        t_best = tt;
        k_best = k;
      }
    }
    const double vmax = sep_.max_speed(cell_d, c.z_d);
    const double eff = cell_d - c.z_d;
    if (vmax < best_vmax || (vmax == best_vmax && eff < best.effective)) {
      best_vmax = vmax;
      best.distance = cell_d;
      best.z_d = c.z_d;
      best.effective = eff;
      best.capsule = k_best;
      best.point = add(c.near, mul(sub(c.far, c.near), s_best));
      best.arm_point = add(sf.caps[k_best].a, mul(sub(sf.caps[k_best].b, sf.caps[k_best].a), t_best));
      best.occluded = true;
      best.unobserved = true;
    }
  }
  out_.occupied_cells = occupied;
  out_.unobserved_cells = static_cast<int>(static_cells_.size());
  geom_ = best;
  have_geometry_ = true;
  if (best.distance < kInf) {
    Vec3 u = sub(best.point, best.arm_point);
    const double len = std::sqrt(dot(u, u));
    v_r_ = len > 1e-9 ? robot_speed_toward(robot, mul(u, 1 / len), false) : robot_speed_toward(robot, u, true);
  } else {
    v_r_ = robot_speed_toward(robot, Vec3{}, true);
  }
  decide(now_ns);
  const double elapsed = static_cast<double>(clock_now() - t0) * 1e-9;
  out_.processing_time = elapsed;
  if (elapsed > cfg_.faults.processing_deadline) {
    latch(Fault::Deadline, now_ns, elapsed, cfg_.faults.processing_deadline);
    decide(now_ns);
  }
  return out_;
}

}  // namespace pbd::safety
