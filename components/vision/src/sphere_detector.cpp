// pbd::vision — sphere detection in depth images (see sphere_detector.hpp).
#include <pbd/vision/sphere_detector.hpp>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace pbd::vision {

namespace {

void require(bool ok, const char* field, double value, const char* limit) {
  if (ok) return;
  std::ostringstream m;
  m << field << " = " << value << " must be " << limit;
  throw std::invalid_argument(m.str());
}

double norm(const Vec3& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

}  // namespace

void validate(const SphereDetectorConfig& c) {
  require(c.intrinsics.fx > 0 && c.intrinsics.fy > 0, "intrinsics.fx/fy", std::min(c.intrinsics.fx, c.intrinsics.fy), "> 0");
  require(c.width > 0 && c.width <= 4096, "width", c.width, "in 1..4096");
  require(c.height > 0 && c.height <= 4096, "height", c.height, "in 1..4096");
  require(c.radius > 0.005 && c.radius <= 0.5, "radius", c.radius, "in (0.005, 0.5] m");
  require(c.min_range > 0, "min_range", c.min_range, "> 0 m");
  require(c.max_range > c.min_range, "max_range", c.max_range, "> min_range");
  require(c.seed_step >= 1 && c.seed_step <= 16, "seed_step", c.seed_step, "in 1..16");
  require(c.tolerance_margin >= 0 && c.tolerance_margin < 0.1, "tolerance_margin", c.tolerance_margin, "in [0, 0.1) m");
  require(c.min_disc_fraction >= 0 && c.min_disc_fraction <= 1, "min_disc_fraction", c.min_disc_fraction, "in [0, 1]");
  require(c.min_ring_fraction >= 0 && c.min_ring_fraction <= 1, "min_ring_fraction", c.min_ring_fraction, "in [0, 1]");
  require(c.min_inliers >= 4, "min_inliers", c.min_inliers, ">= 4");
  require(c.radius_tolerance > 0 && c.radius_tolerance <= 1, "radius_tolerance", c.radius_tolerance, "in (0, 1]");
}

SphereDetector::SphereDetector(const SphereDetectorConfig& config) : cfg_(config) {
  validate(cfg_);
  lut_.assign(65536, 0.f);
  for (int code = 0; code < 65536; ++code) {
    const double z = safety::to_metres(static_cast<std::uint16_t>(code), cfg_.unit);
    if (z >= cfg_.min_range && z <= cfg_.max_range) lut_[static_cast<std::size_t>(code)] = static_cast<float>(z);
  }
  z_.assign(static_cast<std::size_t>(cfg_.width) * cfg_.height, 0.f);
  rx_.resize(static_cast<std::size_t>(cfg_.width));
  ry_.resize(static_cast<std::size_t>(cfg_.height));
  for (int u = 0; u < cfg_.width; ++u) rx_[u] = static_cast<float>((u - cfg_.intrinsics.cx) / cfg_.intrinsics.fx);
  for (int v = 0; v < cfg_.height; ++v) ry_[v] = static_cast<float>((v - cfg_.intrinsics.cy) / cfg_.intrinsics.fy);
}

double SphereDetector::tolerance(double z) const noexcept {
  return 2.5 * safety::depth_noise_sigma(z) + 0.5 * safety::depth_resolution(z, cfg_.unit) + cfg_.tolerance_margin;
}

Vec3 SphereDetector::point(int u, int v) const noexcept {
  const double z = z_[static_cast<std::size_t>(v) * cfg_.width + u];
  return {rx_[u] * z, ry_[v] * z, z};
}

double SphereDetector::score(const Vec3& c, double& disc) const noexcept {
  const double r = cfg_.radius;
  const double fx = cfg_.intrinsics.fx, fy = cfg_.intrinsics.fy;
  const double uc = fx * c[0] / c[2] + cfg_.intrinsics.cx, vc = fy * c[1] / c[2] + cfg_.intrinsics.cy;
  const double R = fx * r / c[2];
  const double tol = tolerance(c[2] - r);
  const int step = std::max(1, static_cast<int>(R / 6));
  const double Rin = 0.85 * R;
  int n = 0, inl = 0;
  const int W = cfg_.width, H = cfg_.height;
  for (int v = static_cast<int>(std::ceil(vc - Rin)); v <= static_cast<int>(vc + Rin); v += step) {
    if (v < 0 || v >= H) continue;
    for (int u = static_cast<int>(std::ceil(uc - Rin)); u <= static_cast<int>(uc + Rin); u += step) {
      if (u < 0 || u >= W) continue;
      const double du = u - uc, dv = (v - vc) * fx / fy;
      if (du * du + dv * dv > Rin * Rin) continue;
      ++n;
      if (z_[static_cast<std::size_t>(v) * W + u] <= 0.f) continue;
      const Vec3 p = point(u, v);
      const double d = std::fabs(norm({p[0] - c[0], p[1] - c[1], p[2] - c[2]}) - r);
      if (d < tol) ++inl;
    }
  }
  disc = n > 0 ? static_cast<double>(inl) / n : 0.0;
  int ring = 0, behind = 0;
  constexpr int kAngles = 24;
  for (double k : {1.35, 1.7}) {
    for (int a = 0; a < kAngles; ++a) {
      const double ang = 2.0 * M_PI * a / kAngles;
      const int u = static_cast<int>(std::lround(uc + k * R * std::cos(ang)));
      const int v = static_cast<int>(std::lround(vc + k * R * std::sin(ang) * fy / fx));
      if (u < 0 || u >= W || v < 0 || v >= H) continue;
      ++ring;
      const float z = z_[static_cast<std::size_t>(v) * W + u];
      if (z <= 0.f || z > c[2]) ++behind;
    }
  }
  const double ring_fraction = ring > 0 ? static_cast<double>(behind) / ring : 0.0;
  return ring_fraction < cfg_.min_ring_fraction ? 0.0 : disc * ring_fraction;
}

int SphereDetector::refine(Vec3& c, double tol, double& rms) const noexcept {
  const double r = cfg_.radius;
  const double fx = cfg_.intrinsics.fx, fy = cfg_.intrinsics.fy;
  const int W = cfg_.width, H = cfg_.height;
  int n = 0;
  for (int it = 0; it < 10; ++it) {
    const double gate = it < 2 ? 1.5 * tol : tol;
    const double uc = fx * c[0] / c[2] + cfg_.intrinsics.cx, vc = fy * c[1] / c[2] + cfg_.intrinsics.cy;
    const double R = 0.9 * fx * r / c[2];   // inside the silhouette: grazing edge pixels and what touches the ball stay out
    double A[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}, b[3] = {0, 0, 0}, ss = 0;
    n = 0;
    for (int v = std::max(0, static_cast<int>(vc - R)); v <= std::min(H - 1, static_cast<int>(vc + R)); ++v) {
      for (int u = std::max(0, static_cast<int>(uc - R)); u <= std::min(W - 1, static_cast<int>(uc + R)); ++u) {
        const double du = u - uc, dv = (v - vc) * fx / fy;
        if (du * du + dv * dv > R * R) continue;
        if (z_[static_cast<std::size_t>(v) * W + u] <= 0.f) continue;
        const Vec3 p = point(u, v);
        const Vec3 d{p[0] - c[0], p[1] - c[1], p[2] - c[2]};
        const double l = norm(d);
        const double e = l - r;
        if (!(std::fabs(e) < gate) || l < 1e-9) continue;
        const double J[3] = {-d[0] / l, -d[1] / l, -d[2] / l};
        for (int i = 0; i < 3; ++i) {
          for (int j = 0; j < 3; ++j) A[i][j] += J[i] * J[j];
          b[i] -= J[i] * e;
        }
        ss += e * e;
        ++n;
      }
    }
    if (n < 4) break;
    rms = std::sqrt(ss / n);
    const double det = A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
                       A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
    if (!(std::fabs(det) > 1e-12)) break;
    double x[3];
    for (int k = 0; k < 3; ++k) {   // Cramer's rule
      double M[3][3];
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) M[i][j] = j == k ? b[i] : A[i][j];
      x[k] = (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
              M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0])) / det;
    }
    const double step = std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    const double limit = 0.5 * r;   // a wild step (few points on one side) is clipped
    const double s = step > limit ? limit / step : 1.0;
    for (int i = 0; i < 3; ++i) c[i] += s * x[i];
    if (step < 1e-6 && it >= 3) break;
  }
  return n;
}

double SphereDetector::fitted_radius(const Vec3& c0, double tol) const noexcept {
  // Gauss-Newton on (centre, radius) over the points within 2 tol of the known-radius fit
  const double fx = cfg_.intrinsics.fx, fy = cfg_.intrinsics.fy;
  const int W = cfg_.width, H = cfg_.height;
  double c[4] = {c0[0], c0[1], c0[2], cfg_.radius};
  const double uc = fx * c0[0] / c0[2] + cfg_.intrinsics.cx, vc = fy * c0[1] / c0[2] + cfg_.intrinsics.cy;
  const double R = 0.9 * fx * cfg_.radius / c0[2];
  for (int it = 0; it < 8; ++it) {
    double A[4][4] = {}, b[4] = {};
    int n = 0;
    for (int v = std::max(0, static_cast<int>(vc - R)); v <= std::min(H - 1, static_cast<int>(vc + R)); ++v) {
      for (int u = std::max(0, static_cast<int>(uc - R)); u <= std::min(W - 1, static_cast<int>(uc + R)); ++u) {
        const double du = u - uc, dv = (v - vc) * fx / fy;
        if (du * du + dv * dv > R * R) continue;
        if (z_[static_cast<std::size_t>(v) * W + u] <= 0.f) continue;
        const Vec3 p = point(u, v);
        const Vec3 d0{p[0] - c0[0], p[1] - c0[1], p[2] - c0[2]};
        if (!(std::fabs(norm(d0) - cfg_.radius) < tol)) continue;
        const Vec3 d{p[0] - c[0], p[1] - c[1], p[2] - c[2]};
        const double l = norm(d);
        if (l < 1e-9) continue;
        const double e = l - c[3];
        const double J[4] = {-d[0] / l, -d[1] / l, -d[2] / l, -1.0};
        for (int i = 0; i < 4; ++i) {
          for (int j = 0; j < 4; ++j) A[i][j] += J[i] * J[j];
          b[i] -= J[i] * e;
        }
        ++n;
      }
    }
    if (n < 8) return -1;
    // Gaussian elimination with partial pivoting, 4x4
    double M[4][5];
    for (int i = 0; i < 4; ++i) {
      for (int j = 0; j < 4; ++j) M[i][j] = A[i][j];
      M[i][4] = b[i];
    }
    for (int k = 0; k < 4; ++k) {
      int piv = k;
      for (int i = k + 1; i < 4; ++i)
        if (std::fabs(M[i][k]) > std::fabs(M[piv][k])) piv = i;
      if (std::fabs(M[piv][k]) < 1e-12) return -1;
      for (int j = 0; j < 5; ++j) std::swap(M[k][j], M[piv][j]);
      for (int i = k + 1; i < 4; ++i) {
        const double f = M[i][k] / M[k][k];
        for (int j = k; j < 5; ++j) M[i][j] -= f * M[k][j];
      }
    }
    double x[4];
    for (int i = 3; i >= 0; --i) {
      double sum = M[i][4];
      for (int j = i + 1; j < 4; ++j) sum -= M[i][j] * x[j];
      x[i] = sum / M[i][i];
    }
    for (int i = 0; i < 4; ++i) c[i] += x[i];
    if (!(c[3] > 0 && c[3] < 1.0)) return -1;
  }
  return c[3];
}

SphereDetection SphereDetector::detect(const safety::DepthImageView& image, const std::uint8_t* mask, Roi roi) noexcept {
  SphereDetection out;
  const int W = cfg_.width, H = cfg_.height;
  if (!image.data || image.width != W || image.height != H || image.unit != cfg_.unit) return out;
  const std::size_t N = static_cast<std::size_t>(W) * H;
  for (std::size_t i = 0; i < N; ++i) z_[i] = lut_[image.data[i]];
  if (roi.u1 <= roi.u0 || roi.v1 <= roi.v0) roi = {0, 0, W, H};
  roi.u0 = std::max(0, roi.u0);
  roi.v0 = std::max(0, roi.v0);
  roi.u1 = std::min(W, roi.u1);
  roi.v1 = std::min(H, roi.v1);
  const double r = cfg_.radius, fx = cfg_.intrinsics.fx;
  constexpr int kTop = 8;   // best distinct hypotheses (centres more than r apart), highest score first
  double top_s[kTop] = {0, 0, 0, 0, 0, 0, 0, 0};
  Vec3 top_c[kTop] = {};
  auto keep = [&](double sc, const Vec3& c) {
    for (int k = 0; k < kTop; ++k) {
      if (top_s[k] > 0 && norm({top_c[k][0] - c[0], top_c[k][1] - c[1], top_c[k][2] - c[2]}) < r) {
        if (sc <= top_s[k]) return;
        top_s[k] = 0;   // replaced below
      }
    }
    int slot = -1;
    for (int k = 0; k < kTop; ++k)
      if (slot < 0 || top_s[k] < top_s[slot]) slot = k;
    if (sc > top_s[slot]) {
      top_s[slot] = sc;
      top_c[slot] = c;
    }
  };
  for (int v = roi.v0; v < roi.v1; v += cfg_.seed_step) {
    for (int u = roi.u0; u < roi.u1; u += cfg_.seed_step) {
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      const float z = z_[i];
      if (z <= 0.f || (mask && !mask[i])) continue;
      const Vec3 p = point(u, v);
      const double l = norm(p);
      const Vec3 c{p[0] + r * p[0] / l, p[1] + r * p[1] / l, p[2] + r * p[2] / l};
      const int o = std::max(1, static_cast<int>(0.7 * fx * r / c[2]));
      const double tol = tolerance(z);
      if (tol > 0.5 * r) continue;   // too far for this radius: the noise hides the sphere's shape
      const int ring = static_cast<int>(std::ceil(1.8 * fx * r / c[2]));
      if (u - ring < 0 || u + ring >= W || v - ring < 0 || v + ring >= H) continue;   // its ring must be in view
      // the front point: at least 3 of the 4 points 0.7 projected radii away are farther (by 0.1 r) or have no reading
      int farther = 0;
      const int nu[4] = {u - o, u + o, u, u}, nv[4] = {v, v, v - o, v + o};
      for (int k = 0; k < 4; ++k) {
        const float zn = z_[static_cast<std::size_t>(nv[k]) * W + nu[k]];
        if (zn <= 0.f || zn > z + 0.1 * r) ++farther;
      }
      if (farther < 3) continue;
      ++out.seeds;
      double disc = 0;
      const double sc = score(c, disc);
      if (disc >= cfg_.min_disc_fraction && sc > 0) keep(sc, c);
    }
  }
  // the best hypothesis whose refined fit has enough points and whose free-radius fit agrees with r
  int best = -1;
  Vec3 c{};
  double rms = 0;
  int n = 0;
  for (;;) {
    best = -1;
    for (int k = 0; k < kTop; ++k)
      if (top_s[k] > 0 && (best < 0 || top_s[k] > top_s[best])) best = k;
    if (best < 0) return out;
    c = top_c[best];
    n = refine(c, tolerance(c[2] - r), rms);
    const double rf = fitted_radius(c, tolerance(c[2] - r));
    if (n >= cfg_.min_inliers && c[2] > 0 && std::fabs(rf - r) <= cfg_.radius_tolerance * r) break;
    top_s[best] = 0;
  }
  out.score = top_s[best];
  out.found = true;
  out.centre = c;
  out.u = fx * c[0] / c[2] + cfg_.intrinsics.cx;
  out.v = cfg_.intrinsics.fy * c[1] / c[2] + cfg_.intrinsics.cy;
  out.radius_px = fx * r / c[2];
  out.fit_rms = rms;
  out.inliers = n;
  return out;
}

}  // namespace pbd::vision
