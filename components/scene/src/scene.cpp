#include "pbd/scene/scene.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace pbd::scene {

namespace {

constexpr double kPi = 3.14159265358979323846;
inline Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline Vec3 add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
inline Vec3 mul(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }
inline Vec3 normalise(const Vec3& a) {
  const double n = norm(a);
  return n > 0 ? mul(a, 1 / n) : Vec3{0, 0, 0};
}

inline std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

// Ray (ro, unit rd) against a capsule; the smallest positive t or -1.
inline double capsule_hit(const Vec3& ro, const Vec3& rd, const Capsule& c) {
  const Vec3 ba = sub(c.b, c.a), oa = sub(ro, c.a);
  const double baba = dot(ba, ba), r2 = c.radius * c.radius;
  auto sphere = [&](const Vec3& centre) {
    const Vec3 oc = sub(ro, centre);
    const double b = dot(rd, oc), cc = dot(oc, oc) - r2, h = b * b - cc;
    if (h < 0) return -1.0;
    const double t = -b - std::sqrt(h);
    return t > 0 ? t : -1.0;
  };
  if (baba < 1e-12) return sphere(c.a);
  const double bard = dot(ba, rd), baoa = dot(ba, oa), rdoa = dot(rd, oa), oaoa = dot(oa, oa);
  const double a = baba - bard * bard, b = baba * rdoa - baoa * bard, cc = baba * oaoa - baoa * baoa - r2 * baba;
  if (a > 1e-12) {
    const double h = b * b - a * cc;
    if (h < 0) return -1.0;
    const double t = (-b - std::sqrt(h)) / a;
    const double y = baoa + t * bard;
    if (y > 0 && y < baba) return t > 0 ? t : -1.0;
  }
  const double ta = sphere(c.a), tb = sphere(c.b);
  if (ta < 0) return tb;
  if (tb < 0) return ta;
  return std::min(ta, tb);
}

}  // namespace

Vec3 person_position(const Person& p, double t) noexcept {
  if (p.path.empty()) return {0, 0, 0};
  double s = std::max(0.0, t - p.start_time) * p.speed;
  for (std::size_t i = 0; i + 1 < p.path.size(); ++i) {
    const Vec3 seg = sub(p.path[i + 1], p.path[i]);
    const double L = norm(seg);
    if (s <= L && L > 0) return add(p.path[i], mul(seg, s / L));
    s -= L;
  }
  return p.path.back();
}

Vec3 person_velocity(const Person& p, double t) noexcept {
  if (p.path.size() < 2 || t < p.start_time) return {0, 0, 0};
  double s = (t - p.start_time) * p.speed;
  for (std::size_t i = 0; i + 1 < p.path.size(); ++i) {
    const Vec3 seg = sub(p.path[i + 1], p.path[i]);
    const double L = norm(seg);
    if (s < L && L > 0) return mul(seg, p.speed / L);
    s -= L;
  }
  return {0, 0, 0};
}

std::array<Capsule, kPersonParts> person_capsules(const Person& p, double t) noexcept {
  const Vec3 pos = person_position(p, t);
  Vec3 h{1, 0, 0};
  Vec3 v = person_velocity(p, t);
  v[2] = 0;
  if (norm(v) > 1e-9) {
    h = normalise(v);
  } else if (p.path.size() >= 2) {
    Vec3 seg = sub(p.path.back(), p.path[p.path.size() - 2]);
    seg[2] = 0;
    if (norm(seg) > 1e-9) h = normalise(seg);
  }
  const Vec3 l{-h[1], h[0], 0};
  const double s = p.height / 1.75;
  const double leg_r = 1.25 * p.limb_radius;
  auto at = [&](double side, double up) { return add(add(pos, mul(l, side)), Vec3{0, 0, up}); };
  std::array<Capsule, kPersonParts> c{};
  c[0] = {at(0.1 * s, leg_r), at(0.1 * s, 0.9 * s), leg_r};
  c[1] = {at(-0.1 * s, leg_r), at(-0.1 * s, 0.9 * s), leg_r};
  c[2] = {at(0, 0.95 * s), at(0, 1.40 * s), p.torso_radius};
  c[3] = {at(0, 1.62 * s), at(0, 1.62 * s), 0.11 * s};
  const double side = p.torso_radius + p.limb_radius;
  const Vec3 sl = at(side, 1.42 * s), sr = at(-side, 1.42 * s);
  const double reach = std::max(0.0, p.arm_length - p.limb_radius);
  c[4] = {sl, add(sl, Vec3{0, 0, -reach}), p.limb_radius};
  Vec3 hand = add(sr, Vec3{0, 0, -reach});
  if (p.reaching) {
    const Vec3 d = sub(p.reach_target, sr);
    const double L = norm(d);
    if (L > 1e-9) hand = add(sr, mul(d, std::min(reach, L) / L));
  }
  c[5] = {sr, hand, p.limb_radius};
  return c;
}

ur::Transform look_at(const Vec3& eye, const Vec3& target) noexcept {
  const Vec3 z = normalise(sub(target, eye));
  Vec3 up{0, 0, 1};
  if (norm(cross(z, up)) < 1e-6) up = {0, 1, 0};
  const Vec3 x = normalise(cross(z, up));
  const Vec3 y = cross(z, x);
  ur::Transform T;
  for (int r = 0; r < 3; ++r) {
    T.R[r][0] = x[r];
    T.R[r][1] = y[r];
    T.R[r][2] = z[r];
  }
  T.p = eye;
  return T;
}

std::vector<Capsule> scene_capsules(const Scene& scene, double t, bool robot, bool people) {
  std::vector<Capsule> out;
  if (robot && scene.robot.visible) {
    const ur::Arm& arm = ur::arm(scene.robot.model);
    for (const Capsule& c : ur::link_capsules(arm, scene.robot.q)) out.push_back(c);
    if (scene.robot.tool_radius > 0) out.push_back(ur::tool_capsule(arm, scene.robot.q, scene.robot.tcp, scene.robot.tool_radius));
  }
  if (people)
    for (const Person& p : scene.people)
      for (const Capsule& c : person_capsules(p, t)) out.push_back(c);
  for (const Capsule& c : scene.objects) out.push_back(c);
  return out;
}

Renderer::Renderer(const SensorModel& s) : sensor_(s) {
  if (!(s.width > 0 && s.height > 0)) throw std::invalid_argument("sensor.width/height must be > 0, got " + std::to_string(s.width) + "x" + std::to_string(s.height));
  if (!(s.intrinsics.fx > 0 && s.intrinsics.fy > 0))
    throw std::invalid_argument("sensor.intrinsics.fx/fy must be > 0, got " + std::to_string(s.intrinsics.fx) + ", " + std::to_string(s.intrinsics.fy));
  if (!(s.min_range > 0 && s.max_range > s.min_range))
    throw std::invalid_argument("sensor.max_range = " + std::to_string(s.max_range) + " m must exceed sensor.min_range = " + std::to_string(s.min_range) + " m > 0");
  if (!(s.noise_coefficient >= 0)) throw std::invalid_argument("sensor.noise_coefficient = " + std::to_string(s.noise_coefficient) + " must be >= 0");
  if (!(s.dropout >= 0 && s.dropout < 1)) throw std::invalid_argument("sensor.dropout = " + std::to_string(s.dropout) + " must be in [0, 1)");
  base_to_camera_ = ur::inverse(s.camera_to_base);
  const int N = s.width * s.height;
  dir_.resize(4 * static_cast<std::size_t>(N));
  zbuf_.resize(N);
  shadow_.resize(N);
  const auto& R = s.camera_to_base.R;
  for (int v = 0; v < s.height; ++v)
    for (int u = 0; u < s.width; ++u) {
      const double x = (u - s.intrinsics.cx) / s.intrinsics.fx, y = (v - s.intrinsics.cy) / s.intrinsics.fy;
      const Vec3 d{R[0][0] * x + R[0][1] * y + R[0][2], R[1][0] * x + R[1][1] * y + R[1][2], R[2][0] * x + R[2][1] * y + R[2][2]};
      const double n = norm(d);
      float* o = &dir_[4 * static_cast<std::size_t>(v * s.width + u)];
      o[0] = static_cast<float>(d[0] / n);
      o[1] = static_cast<float>(d[1] / n);
      o[2] = static_cast<float>(d[2] / n);
      o[3] = static_cast<float>(1.0 / n);   // z = t / |d|
    }
}

namespace {
struct Rect {
  int u0, u1, v0, v1;   // inclusive-exclusive
};
Rect project_sphere(const ur::Transform& base_to_camera, const SensorModel& s, const Vec3& centre, double R) {
  const Vec3 c = ur::transform_point(base_to_camera, centre);
  Rect full{0, s.width, 0, s.height};
  if (c[2] - R < 0.05) return full;
  const double zn = c[2] - R, zf = c[2] + R;
  const double xl = std::min((c[0] - R) / zn, (c[0] - R) / zf), xh = std::max((c[0] + R) / zn, (c[0] + R) / zf);
  const double yl = std::min((c[1] - R) / zn, (c[1] - R) / zf), yh = std::max((c[1] + R) / zn, (c[1] + R) / zf);
  Rect r;
  r.u0 = std::max(0, static_cast<int>(std::floor(s.intrinsics.cx + s.intrinsics.fx * xl)) - 1);
  r.u1 = std::min(s.width, static_cast<int>(std::ceil(s.intrinsics.cx + s.intrinsics.fx * xh)) + 2);
  r.v0 = std::max(0, static_cast<int>(std::floor(s.intrinsics.cy + s.intrinsics.fy * yl)) - 1);
  r.v1 = std::min(s.height, static_cast<int>(std::ceil(s.intrinsics.cy + s.intrinsics.fy * yh)) + 2);
  return r;
}
}  // namespace

void Renderer::cast_capsule(const Capsule& c) {
  const Vec3 mid = mul(add(c.a, c.b), 0.5);
  const Rect r = project_sphere(base_to_camera_, sensor_, mid, norm(sub(c.b, c.a)) / 2 + c.radius);
  const Vec3& o = sensor_.camera_to_base.p;
  for (int v = r.v0; v < r.v1; ++v)
    for (int u = r.u0; u < r.u1; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * sensor_.width + u;
      const float* d = &dir_[4 * i];
      const double t = capsule_hit(o, Vec3{d[0], d[1], d[2]}, c);
      if (t > 0) {
        const float z = static_cast<float>(t * d[3]);
        if (z < zbuf_[i]) zbuf_[i] = z;
      }
    }
}

void Renderer::cast_box(const Box& b) {
  const Vec3 mid = mul(add(b.min, b.max), 0.5);
  const Rect r = project_sphere(base_to_camera_, sensor_, mid, norm(sub(b.max, b.min)) / 2);
  const Vec3& o = sensor_.camera_to_base.p;
  for (int v = r.v0; v < r.v1; ++v)
    for (int u = r.u0; u < r.u1; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * sensor_.width + u;
      const float* d = &dir_[4 * i];
      double t0 = -1e30, t1 = 1e30;
      bool miss = false;
      for (int k = 0; k < 3 && !miss; ++k) {
        if (std::abs(d[k]) < 1e-12) {
          if (o[k] < b.min[k] || o[k] > b.max[k]) miss = true;
          continue;
        }
        double ta = (b.min[k] - o[k]) / d[k], tb = (b.max[k] - o[k]) / d[k];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
        if (t0 > t1) miss = true;
      }
      if (miss || t0 <= 0) continue;
      const float z = static_cast<float>(t0 * d[3]);
      if (z < zbuf_[i]) zbuf_[i] = z;
    }
}

void Renderer::render(const Scene& scene, double t, std::uint64_t seed, std::uint64_t frame_index, std::uint16_t* raw,
                      float* true_depth) {
  const SensorModel& s = sensor_;
  const int W = s.width, H = s.height, N = W * H;
  const Vec3& o = s.camera_to_base.p;
  const Room& room = scene.room;
  for (int i = 0; i < N; ++i) {
    const float* d = &dir_[4 * static_cast<std::size_t>(i)];
    double tm = 1e30;
    for (int k = 0; k < 3; ++k) {
      if (d[k] > 1e-12) tm = std::min(tm, (room.max[k] - o[k]) / d[k]);
      else if (d[k] < -1e-12) tm = std::min(tm, (room.min[k] - o[k]) / d[k]);
    }
    zbuf_[i] = tm > 0 && tm < 1e29 ? static_cast<float>(tm * d[3]) : 0.f;
  }
  for (const Box& b : scene.boxes) cast_box(b);
  caps_.clear();
  if (scene.robot.visible) {
    const ur::Arm& arm = ur::arm(scene.robot.model);
    for (const Capsule& c : ur::link_capsules(arm, scene.robot.q)) caps_.push_back(c);
    if (scene.robot.tool_radius > 0) caps_.push_back(ur::tool_capsule(arm, scene.robot.q, scene.robot.tcp, scene.robot.tool_radius));
  }
  for (const Person& p : scene.people)
    for (const Capsule& c : person_capsules(p, t)) caps_.push_back(c);
  for (const Capsule& c : scene.objects) caps_.push_back(c);
  for (const Capsule& c : caps_) cast_capsule(c);
  if (true_depth) std::copy(zbuf_.begin(), zbuf_.end(), true_depth);

  // IR projector shadows: the projector sits at +baseline along the camera x; a near object hides the
  // pattern on the far surface for fx * b * (1/z_near - 1/z_far) pixels to the left of its left edge.
  std::fill(shadow_.begin(), shadow_.end(), std::uint8_t{0});
  if (s.shadows && s.baseline > 0) {
    for (int v = 0; v < H; ++v) {
      const float* z = &zbuf_[static_cast<std::size_t>(v) * W];
      std::uint8_t* sh = &shadow_[static_cast<std::size_t>(v) * W];
      for (int u = 1; u < W; ++u) {
        const float zn = z[u], zf = z[u - 1];
        if (!(zn > 0) || !(zf > zn + 0.05f)) continue;
        const double w = s.intrinsics.fx * s.baseline * (1.0 / zn - 1.0 / zf);
        const int n = static_cast<int>(std::ceil(w));
        for (int k = 1; k <= n && u - k >= 0; ++k)
          if (z[u - k] > zn + 0.05f) sh[u - k] = 1;
      }
    }
  }
  const std::uint64_t base = splitmix(seed ^ splitmix(frame_index + 0x51ED));
  for (int i = 0; i < N; ++i) {
    double z = zbuf_[i];
    if (shadow_[i] || !(z >= s.min_range) || z > s.max_range) {
      raw[i] = safety::kNoReading;
      continue;
    }
    const std::uint64_t h1 = splitmix(base + static_cast<std::uint64_t>(i));
    if (s.dropout > 0 && (h1 >> 11) * (1.0 / 9007199254740992.0) < s.dropout) {
      raw[i] = safety::kNoReading;
      continue;
    }
    if (s.noise_coefficient > 0) {
      const std::uint64_t h2 = splitmix(h1 ^ 0xA5A5A5A5A5A5A5A5ULL);
      const double u1 = ((h2 >> 32) + 0.5) * (1.0 / 4294967296.0), u2 = ((h2 & 0xFFFFFFFFULL) + 0.5) * (1.0 / 4294967296.0);
      const double g = std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * kPi * u2);
      z += s.noise_coefficient * z * z * g;
    }
    raw[i] = safety::metres_to_raw(z);
  }
}

std::vector<std::uint16_t> Renderer::render(const Scene& scene, double t, std::uint64_t seed, std::uint64_t frame_index) {
  std::vector<std::uint16_t> out(static_cast<std::size_t>(sensor_.width) * sensor_.height);
  render(scene, t, seed, frame_index, out.data());
  return out;
}

}  // namespace pbd::scene
