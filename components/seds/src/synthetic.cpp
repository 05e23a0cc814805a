// Synthetic demonstrations: known shapes and a linear stable system. See synthetic.hpp.
#include "pbd/seds/synthetic.hpp"

#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <random>
#include <sstream>

namespace pbd::seds {
namespace {

constexpr double kPi = 3.14159265358979323846;

[[noreturn]] void bad_option(const std::string& field, double value, const std::string& limit) {
  std::ostringstream os;
  os << "synthetic demos: option '" << field << "' = " << value << " is invalid (" << limit << ")";
  throw Error(os.str());
}

// Minimum-jerk timing law and its derivative w.r.t. τ.
double mj(double tau) { return tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau); }
double mj_d(double tau) { return 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau); }

// 2-D planar path p(s) and dp/ds for the shapes. Size ~1, p(1) = 0.
void planar(SyntheticShape shape, double s, double& x, double& y, double& dx, double& dy) {
  switch (shape) {
    case SyntheticShape::SShape:
      x = -0.5 * std::sin(2.0 * kPi * s);
      y = 1.0 - s;
      dx = -0.5 * 2.0 * kPi * std::cos(2.0 * kPi * s);
      dy = -1.0;
      return;
    case SyntheticShape::CShape: {
      const double th = 0.5 * kPi + kPi * s;
      x = 0.5 * std::cos(th);
      y = 0.5 + 0.5 * std::sin(th);
      dx = -0.5 * kPi * std::sin(th);
      dy = 0.5 * kPi * std::cos(th);
      return;
    }
    case SyntheticShape::Angle: {
      // Arc-length parametrised: segment (−0.6,1)→(−0.6,0.15), quarter arc centred (−0.45,0.15), segment →(0,0).
      const double r = 0.15, l1 = 0.85, l2 = 0.5 * kPi * r, l3 = 0.45, L = l1 + l2 + l3;
      const double sig = s * L;
      if (sig <= l1) {
        x = -0.6; y = 1.0 - sig; dx = 0.0; dy = -L;
      } else if (sig <= l1 + l2) {
        const double a = kPi + (sig - l1) / r;  // from π to 3π/2
        x = -0.45 + r * std::cos(a);
        y = 0.15 + r * std::sin(a);
        dx = -std::sin(a) * L;
        dy = std::cos(a) * L;
      } else {
        x = -0.45 + (sig - l1 - l2); y = 0.0; dx = L; dy = 0.0;
      }
      return;
    }
    case SyntheticShape::Spiral: {
      const double turns = 1.5, th = 2.0 * kPi * turns * s, rr = 1.0 - s;
      x = rr * std::cos(th);
      y = rr * std::sin(th);
      dx = -std::cos(th) - rr * 2.0 * kPi * turns * std::sin(th);
      dy = -std::sin(th) + rr * 2.0 * kPi * turns * std::cos(th);
      return;
    }
    case SyntheticShape::Line:
    case SyntheticShape::Linear:
      x = 1.0 - s; y = 1.0 - s; dx = -1.0; dy = -1.0;
      return;
  }
}

// d-dimensional path: planar shape in the first two coordinates, extra coordinates c_i (1 − s).
void path(SyntheticShape shape, int d, double s, Eigen::Ref<Eigen::VectorXd> p, Eigen::Ref<Eigen::VectorXd> dp) {
  if (d == 1) {
    p(0) = 1.0 - s;
    dp(0) = -1.0;
    return;
  }
  double x = 0, y = 0, dx = 0, dy = 0;
  planar(shape, s, x, y, dx, dy);
  p(0) = x; p(1) = y; dp(0) = dx; dp(1) = dy;
  for (int i = 2; i < d; ++i) {
    const double c = (shape == SyntheticShape::Line ? 1.0 : 0.8 / (i - 1)) * ((i % 2) ? -1.0 : 1.0);
    p(i) = c * (1.0 - s);
    dp(i) = -c;
  }
}

int jittered(int base, double jitter, std::mt19937_64& rng) {
  if (jitter <= 0.0) return base;
  std::uniform_real_distribution<double> u(-jitter, jitter);
  return std::max(3, static_cast<int>(std::lround(base * (1.0 + u(rng)))));
}

double jittered(double base, double jitter, std::mt19937_64& rng) {
  if (jitter <= 0.0) return base;
  std::uniform_real_distribution<double> u(-jitter, jitter);
  return base * (1.0 + u(rng));
}

}  // namespace

SyntheticShape parse_synthetic_shape(const std::string& name) {
  std::string n;
  for (char c : name)
    if (c != '_' && c != '-' && c != ' ') n += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (n == "sshape" || n == "s") return SyntheticShape::SShape;
  if (n == "cshape" || n == "c") return SyntheticShape::CShape;
  if (n == "angle") return SyntheticShape::Angle;
  if (n == "spiral") return SyntheticShape::Spiral;
  if (n == "line") return SyntheticShape::Line;
  if (n == "linear") return SyntheticShape::Linear;
  throw Error("synthetic demos: unknown shape '" + name + "' (sshape, cshape, angle, spiral, line, linear)");
}

std::string to_string(SyntheticShape shape) {
  switch (shape) {
    case SyntheticShape::SShape: return "sshape";
    case SyntheticShape::CShape: return "cshape";
    case SyntheticShape::Angle: return "angle";
    case SyntheticShape::Spiral: return "spiral";
    case SyntheticShape::Line: return "line";
    case SyntheticShape::Linear: return "linear";
  }
  return "?";
}

Eigen::MatrixXd default_stable_matrix(int d) {
  if (d < 1 || d > 7) bad_option("dim", d, "1..7");
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(d, d);
  for (int i = 0; i < d; ++i) A(i, i) = -(1.0 + 0.5 * i);
  for (int i = 0; i + 1 < d; ++i) {
    A(i, i + 1) = 0.8;
    A(i + 1, i) = -0.8;
  }
  return A;
}

DemoSet make_synthetic_demos(const SyntheticOptions& o) {
  if (o.dim < 1 || o.dim > 7) bad_option("dim", o.dim, "1..7");
  if (o.n_demos < 1) bad_option("n_demos", o.n_demos, ">= 1");
  if (o.points < 3) bad_option("points", o.points, ">= 3");
  if (!(o.rate_hz > 0.0)) bad_option("rate_hz", o.rate_hz, "> 0");
  if (!(o.length_jitter >= 0.0 && o.length_jitter <= 0.9)) bad_option("length_jitter", o.length_jitter, "0..0.9");
  if (!(o.rate_jitter >= 0.0 && o.rate_jitter <= 0.9)) bad_option("rate_jitter", o.rate_jitter, "0..0.9");
  if (!(o.noise_std >= 0.0)) bad_option("noise_std", o.noise_std, ">= 0");
  if (!(o.start_spread >= 0.0)) bad_option("start_spread", o.start_spread, ">= 0");
  if (o.pause_start < 0) bad_option("pause_start", o.pause_start, ">= 0");
  if (o.pause_end < 0) bad_option("pause_end", o.pause_end, ">= 0");
  if (!(o.units_scale > 0.0)) bad_option("units_scale", o.units_scale, "> 0");
  if (!(o.linear_duration > 0.0)) bad_option("linear_duration", o.linear_duration, "> 0");
  const int d = o.dim;
  if (o.target.size() != 0 && o.target.size() != d) bad_option("target size", static_cast<double>(o.target.size()), "dim");
  const Eigen::VectorXd target = o.target.size() ? o.target : Eigen::VectorXd::Zero(d);
  Eigen::MatrixXd A;
  if (o.shape == SyntheticShape::Linear) {
    A = o.A.size() ? o.A : default_stable_matrix(d);
    if (A.rows() != d || A.cols() != d) bad_option("A rows", static_cast<double>(A.rows()), "dim x dim");
  }

  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  DemoSet set;
  set.name = to_string(o.shape);
  set.units = o.units;
  set.frame = "base";
  Eigen::VectorXd p(d), dp(d);
  for (int n = 0; n < o.n_demos; ++n) {
    const int m = jittered(o.points, o.length_jitter, rng);
    Eigen::VectorXd delta(d);
    for (int i = 0; i < d; ++i) delta(i) = normal(rng);
    Demo demo;
    const int N = o.pause_start + m + o.pause_end;
    demo.t.resize(N);
    demo.pos.resize(d, N);
    Eigen::MatrixXd vel = Eigen::MatrixXd::Zero(d, N);
    Eigen::MatrixXd motion(d, m), mvel(d, m);
    double dt;
    if (o.shape == SyntheticShape::Linear) {
      const double duration = jittered(o.linear_duration, o.rate_jitter, rng);
      dt = duration / (m - 1);
      const Eigen::VectorXd x0 = delta / std::max(delta.norm(), 1e-12);
      for (int j = 0; j < m; ++j) {
        const Eigen::MatrixXd E = (A * (j * dt)).exp();
        motion.col(j) = E * x0;
        mvel.col(j) = A * motion.col(j);
      }
    } else {
      const double rate = jittered(o.rate_hz, o.rate_jitter, rng);
      dt = 1.0 / rate;
      const double duration = (m - 1) * dt;
      delta *= o.start_spread;
      for (int j = 0; j < m; ++j) {
        const double tau = static_cast<double>(j) / (m - 1);
        const double s = mj(tau), sd = mj_d(tau) / duration;  // ds/dt
        path(o.shape, d, s, p, dp);
        const double w = (1.0 - s) * (1.0 - s), wd = -2.0 * (1.0 - s);
        motion.col(j) = p + w * delta;
        mvel.col(j) = (dp + wd * delta) * sd;
      }
    }
    for (int j = 0; j < N; ++j) {
      demo.t[j] = j * dt;
      const int jm = std::clamp(j - o.pause_start, 0, m - 1);
      demo.pos.col(j) = target + o.units_scale * motion.col(jm);
      const bool moving = j >= o.pause_start && j < o.pause_start + m;
      if (moving) vel.col(j) = o.units_scale * mvel.col(jm);
    }
    if (o.noise_std > 0.0)
      for (int j = 0; j < N; ++j)
        for (int i = 0; i < d; ++i) demo.pos(i, j) += o.noise_std * normal(rng);
    if (o.with_velocity) demo.vel = vel;
    demo.source = "synthetic " + set.name + " demo " + std::to_string(n);
    set.demos.push_back(std::move(demo));
  }
  return set;
}

DemoSet make_linear_demos(const Eigen::MatrixXd& A, const Eigen::MatrixXd& starts, int points, double duration) {
  const int d = static_cast<int>(A.rows());
  if (d < 1 || d > 7 || A.cols() != d) bad_option("A rows", static_cast<double>(A.rows()), "square, 1..7");
  if (starts.rows() != d) bad_option("starts rows", static_cast<double>(starts.rows()), "A rows");
  if (points < 3) bad_option("points", points, ">= 3");
  if (!(duration > 0.0)) bad_option("duration", duration, "> 0");
  DemoSet set;
  set.name = "linear";
  const double dt = duration / (points - 1);
  for (int n = 0; n < starts.cols(); ++n) {
    Demo demo;
    demo.t.resize(points);
    demo.pos.resize(d, points);
    demo.vel.resize(d, points);
    for (int j = 0; j < points; ++j) {
      demo.t[j] = j * dt;
      demo.pos.col(j) = (A * (j * dt)).exp() * starts.col(n);
      demo.vel.col(j) = A * demo.pos.col(j);
    }
    demo.source = "synthetic linear demo " + std::to_string(n);
    set.demos.push_back(std::move(demo));
  }
  return set;
}

}  // namespace pbd::seds
