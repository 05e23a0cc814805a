// Dynamical-system evaluation and reproduction. See ds.hpp.
#include "pbd/seds/ds.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace pbd::seds {
namespace {

constexpr double kLog2Pi = 1.8378770664093454836;
using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxDim, 1>;
using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxDim, kMaxDim>;

[[noreturn]] void bad(const std::string& what) { throw Error("ds model: " + what); }

std::string comp(const char* field, int k) { return std::string(field) + "[" + std::to_string(k) + "]"; }

}  // namespace

void validate(const DsModel& m) {
  const int d = m.d;
  if (d < 1 || d > kMaxDim) bad("d = " + std::to_string(d) + " outside 1.." + std::to_string(kMaxDim));
  const int K = static_cast<int>(m.mu.cols());
  if (K < 1) bad("no components (mu has 0 columns)");
  if (m.mu.rows() != d) bad("mu has " + std::to_string(m.mu.rows()) + " rows, d = " + std::to_string(d));
  if (m.priors.size() != K) bad("priors has " + std::to_string(m.priors.size()) + " entries, K = " + std::to_string(K));
  if (static_cast<int>(m.sigma.size()) != K) bad("sigma has " + std::to_string(m.sigma.size()) + " matrices, K = " + std::to_string(K));
  if (static_cast<int>(m.A.size()) != K) bad("A has " + std::to_string(m.A.size()) + " matrices, K = " + std::to_string(K));
  if (!m.mu.allFinite()) bad("mu is not finite");
  for (int k = 0; k < K; ++k) {
    if (!(m.priors(k) > 0) || !std::isfinite(m.priors(k))) bad(comp("priors", k) + " must be positive and finite");
    if (m.sigma[k].rows() != d || m.sigma[k].cols() != d) bad(comp("sigma", k) + " is not d×d");
    if (m.A[k].rows() != d || m.A[k].cols() != d) bad(comp("A", k) + " is not d×d");
    if (!m.sigma[k].allFinite()) bad(comp("sigma", k) + " is not finite");
    if (!m.A[k].allFinite()) bad(comp("A", k) + " is not finite");
    Eigen::LLT<Eigen::MatrixXd> llt(0.5 * (m.sigma[k] + m.sigma[k].transpose()));
    if (llt.info() != Eigen::Success) bad(comp("sigma", k) + " is not positive definite");
  }
  if (m.target.size() != d) bad("target has " + std::to_string(m.target.size()) + " entries, d = " + std::to_string(d));
  if (!m.target.allFinite()) bad("target is not finite");
  if (!(m.scale > 0) || !std::isfinite(m.scale)) bad("scale must be positive and finite");
  if (m.P.size() != 0 && (m.P.rows() != d || m.P.cols() != d)) bad("P is not d×d");
  if (m.P.size() != 0 && !m.P.allFinite()) bad("P is not finite");
  if (m.P.size() != 0) {
    if ((m.P - m.P.transpose()).cwiseAbs().maxCoeff() > 1e-12 * (1.0 + m.P.cwiseAbs().maxCoeff()))
      bad("P is not symmetric");
    Eigen::LLT<Eigen::MatrixXd> llt(m.P);
    if (llt.info() != Eigen::Success) bad("P is not positive definite");
  }
  const std::string sh = check_shaping(m.shaping);
  if (!sh.empty()) bad(sh);
}

std::string check_shaping(const VelocityShaping& s) {
  std::ostringstream os;
  const auto field = [&](const char* name, double v) {
    if (!(v >= 0) || !std::isfinite(v)) {
      os << "shaping." << name << " = " << v << " must be finite and >= 0";
      return false;
    }
    return true;
  };
  if (!field("min_rate", s.min_rate) || !field("rate_radius", s.rate_radius) || !field("max_speed", s.max_speed) ||
      !field("speed_onset", s.speed_onset) || !field("approach_rate", s.approach_rate))
    return os.str();
  if (s.min_rate > 0 && !(s.rate_radius > 0)) {
    os << "shaping.rate_radius = " << s.rate_radius << " must be > 0 when min_rate (" << s.min_rate << ") is set";
    return os.str();
  }
  if (s.max_speed > 0 && !(s.speed_onset > 0 && s.speed_onset < s.max_speed)) {
    os << "shaping.speed_onset = " << s.speed_onset << " must be in (0, max_speed = " << s.max_speed << ")";
    return os.str();
  }
  return "";
}

bool uses_lyapunov_matrix(const DsModel& m) { return m.P.size() != 0 && !m.P.isIdentity(0.0); }

const char* stability_margin_formula(const DsModel& m) {
  return uses_lyapunov_matrix(m) ? "max_k λmax(A_kᵀP + P A_k)" : "max_k λmax(A_k + A_kᵀ)";
}

double stability_margin(const DsModel& m, int* worst_component) {
  const int d = m.d;
  const bool with_p = uses_lyapunov_matrix(m);
  double worst = -std::numeric_limits<double>::infinity();
  if (worst_component) *worst_component = -1;
  for (std::size_t k = 0; k < m.A.size(); ++k) {
    const Eigen::MatrixXd& A = m.A[k];
    if (A.rows() != d || A.cols() != d) bad(comp("A", static_cast<int>(k)) + " is not d×d");
    if (!A.allFinite()) {
      if (worst_component) *worst_component = static_cast<int>(k);
      return std::numeric_limits<double>::infinity();
    }
    const Eigen::MatrixXd B = with_p ? Eigen::MatrixXd(A.transpose() * m.P + m.P * A) : Eigen::MatrixXd(A + A.transpose());
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (B + B.transpose()), Eigen::EigenvaluesOnly);
    const double lam = es.eigenvalues().maxCoeff();
    if (!(lam <= worst)) {  // also catches NaN
      worst = std::isnan(lam) ? std::numeric_limits<double>::infinity() : lam;
      if (worst_component) *worst_component = static_cast<int>(k);
    }
  }
  return worst;
}

DsEvaluator::DsEvaluator(const DsModel& m) {
  validate(m);
  d_ = m.d;
  K_ = m.k();
  scale_ = m.scale;
  target_ = m.target;
  with_p_ = uses_lyapunov_matrix(m);
  P_ = with_p_ ? m.P : Eigen::MatrixXd::Identity(d_, d_);
  shaping_ = m.shaping;
  mu_ = m.mu;
  A_ = m.A;
  logc_.resize(K_);
  inv_.resize(K_);
  const double psum = m.priors.sum();
  for (int k = 0; k < K_; ++k) {
    const Eigen::MatrixXd S = 0.5 * (m.sigma[k] + m.sigma[k].transpose());
    Eigen::LLT<Eigen::MatrixXd> llt(S);
    const double logdet = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
    inv_[k] = llt.solve(Eigen::MatrixXd::Identity(d_, d_));
    inv_[k] = 0.5 * (inv_[k] + inv_[k].transpose()).eval();
    logc_(k) = std::log(m.priors(k) / psum) - 0.5 * logdet - 0.5 * d_ * kLog2Pi;
  }
}

bool DsEvaluator::set_target(const Eigen::Ref<const Eigen::VectorXd>& t) {
  if (t.size() != d_ || !t.allFinite()) return false;
  target_ = t;
  return true;
}

bool DsEvaluator::set_shaping(const VelocityShaping& s) {
  if (!(s.min_rate >= 0 && s.rate_radius >= 0 && s.max_speed >= 0 && s.speed_onset >= 0 && s.approach_rate >= 0 &&
        std::isfinite(s.min_rate) && std::isfinite(s.rate_radius) && std::isfinite(s.max_speed) &&
        std::isfinite(s.speed_onset) && std::isfinite(s.approach_rate)))
    return false;
  if (s.min_rate > 0 && !(s.rate_radius > 0)) return false;
  if (s.max_speed > 0 && !(s.speed_onset > 0 && s.speed_onset < s.max_speed)) return false;
  shaping_ = s;
  return true;
}

template <bool WithJacobian>
void DsEvaluator::eval(const double* xnp, double* out, double* Jp) const {
  const Eigen::Map<const Eigen::VectorXd> xn(xnp, d_);
  Vec v = Vec::Zero(d_), gbar, diff(d_), q(d_), ax(d_);
  Mat Sa, Sg;
  if (WithJacobian) {
    gbar = Vec::Zero(d_);
    Sa = Mat::Zero(d_, d_);
    Sg = Mat::Zero(d_, d_);
  }
  double m = -std::numeric_limits<double>::infinity(), s = 0.0;
  for (int k = 0; k < K_; ++k) {
    diff.noalias() = xn - mu_.col(k);
    q.noalias() = inv_[k] * diff;
    double l = logc_(k) - 0.5 * diff.dot(q);
    if (!(l > -1e300)) l = -1e300;  // -inf / NaN far away: keep finite (all equal then)
    ax.noalias() = A_[k] * xn;
    if (l > m) {
      const double r = std::isfinite(m) ? std::exp(m - l) : 0.0;
      s *= r;
      v *= r;
      if (WithJacobian) {
        gbar *= r;
        Sa *= r;
        Sg *= r;
      }
      m = l;
    }
    const double w = std::exp(l - m);
    s += w;
    v.noalias() += w * ax;
    if (WithJacobian) {
      Sa.noalias() += w * A_[k];
      Sg.noalias() -= (w * ax) * q.transpose();
      gbar.noalias() -= w * q;
    }
  }
  const double inv_s = 1.0 / s;
  Eigen::Map<Eigen::VectorXd> f(out, d_);
  f = v * inv_s;
  if (WithJacobian) {
    Eigen::Map<Eigen::MatrixXd> J(Jp, d_, d_);
    J = (Sa + Sg) * inv_s;
    J.noalias() -= f * (gbar * inv_s).transpose();
  }
}

namespace {

// Smooth max(1, u) (C¹: a parabola joins 1 and u over |u − 1| < w) and its derivative.
constexpr double kBoostBlend = 0.25;
constexpr double kBoostCap = 1e6;  // where the learned field vanishes (a stall), b would be unbounded
inline double boost(double u, double* db) {
  const double w = kBoostBlend;
  if (!(u > 1.0 - w)) { *db = 0.0; return 1.0; }  // also u NaN: no boost
  if (u >= kBoostCap) { *db = 0.0; return kBoostCap; }
  if (u >= 1.0 + w) { *db = 1.0; return u; }
  const double a = u - 1.0 + w;
  *db = a / (2.0 * w);
  return 1.0 + a * a / (4.0 * w);
}

}  // namespace

// ẋ = σ(‖F‖) F with F = b(x) f(x) (see types.hpp: VelocityShaping). x in original units.
template <bool WithJacobian>
void DsEvaluator::shaped(const double* xp, double* out, double* Jp) const {
  const int d = d_;
  Vec e(d), xn(d), f(d);
  Mat J;
  for (int i = 0; i < d; ++i) {
    e(i) = xp[i] - target_(i);
    xn(i) = e(i) / scale_;
  }
  if (WithJacobian) J.resize(d, d);
  eval<WithJacobian>(xn.data(), f.data(), WithJacobian ? J.data() : nullptr);
  f *= scale_;  // original units; J is dimensionless (the same in both systems)
  const VelocityShaping& sh = shaping_;
  if (sh.min_rate > 0) {
    Vec Pe(d);
    if (with_p_) Pe.noalias() = P_ * e;
    else Pe = e;
    const double r2 = e.dot(Pe), R = sh.rate_radius, fn2 = f.squaredNorm();
    if (r2 > 0 && std::isfinite(r2) && std::isfinite(fn2)) {
      // The speed floor v_min = ρ r R / s (s = √(r² + R²)): b ≥ u = v_min / ‖f‖.
      const double s2 = r2 + R * R, r = std::sqrt(r2), fn = std::sqrt(fn2);
      const double u = fn > 0 ? sh.min_rate * r * R / (std::sqrt(s2) * fn) : kBoostCap;
      double db = 0.0;
      const double b = boost(u, &db);
      if (WithJacobian) {
        if (db != 0.0) {
          // ∇u = u (Pe R²/(r² s²) − Jᵀf/‖f‖²); J_F = b J + f (b' ∇u)ᵀ.
          Vec grad_u(d);
          grad_u.noalias() = J.transpose() * f;
          grad_u *= -u / fn2;
          grad_u += (u * R * R / (r2 * s2)) * Pe;
          J *= b;
          J.noalias() += (db * f) * grad_u.transpose();
        } else {
          J *= b;
        }
      }
      f *= b;
    }
  }
  if (sh.approach_rate > 0) {
    Vec Pe(d);
    if (with_p_) Pe.noalias() = P_ * e;
    else Pe = e;
    const double r2 = e.dot(Pe);
    if (r2 > 0 && std::isfinite(r2)) {
      // −ṙ/r = g/r² with g = −eᵀP F; add −c e, c = smooth max(0, z), z = ρ_a − g/r² (blend width w = ρ_a/4).
      const double g = -Pe.dot(f), z = sh.approach_rate - g / r2, w = 0.25 * sh.approach_rate;
      double c = 0.0, dc = 0.0;
      if (z >= w) {
        c = z;
        dc = 1.0;
      } else if (z > -w) {
        c = (z + w) * (z + w) / (4.0 * w);
        dc = (z + w) / (2.0 * w);
      }
      if (c > 0) {
        if (WithJacobian) {
          // ∇z = −∇g/r² + 2 g Pe/r⁴, ∇g = −(P F + J_Fᵀ P e); J ← J − c I − e (c' ∇z)ᵀ.
          Vec grad_z(d);
          if (with_p_) grad_z.noalias() = P_ * f;
          else grad_z = f;
          grad_z.noalias() += J.transpose() * Pe;  // = −∇g
          grad_z *= 1.0 / r2;
          grad_z += (2.0 * g / (r2 * r2)) * Pe;
          J.diagonal().array() -= c;
          J.noalias() -= (dc * e) * grad_z.transpose();
        }
        f -= c * e;
      }
    }
  }
  if (sh.max_speed > 0) {
    const double v = f.norm(), v0 = sh.speed_onset, span = sh.max_speed - sh.speed_onset;
    if (v > v0 && std::isfinite(v)) {
      const double th = std::tanh((v - v0) / span);
      const double gv = v0 + span * th;  // the new speed, < max_speed
      const double sigma = gv / v;
      if (WithJacobian) {
        const double dg = 1.0 - th * th;                // g'(v)
        const double dsigma = (dg * v - gv) / (v * v);  // σ'(v)
        Vec fTJ(d);
        fTJ.noalias() = J.transpose() * f;  // (fᵀJ)ᵀ
        J *= sigma;
        J.noalias() += (dsigma / v) * f * fTJ.transpose();
      }
      f *= sigma;
    }
  }
  for (int i = 0; i < d; ++i) out[i] = f(i);
  if (WithJacobian) Eigen::Map<Eigen::MatrixXd>(Jp, d, d) = J;
}

void DsEvaluator::velocity_normalised(const Eigen::Ref<const Eigen::VectorXd>& xn, Eigen::Ref<Eigen::VectorXd> xdn) const {
  Vec x = xn, out(d_);
  eval<false>(x.data(), out.data(), nullptr);
  xdn = out;
}

void DsEvaluator::velocity(const double* x, double* xd) const { shaped<false>(x, xd, nullptr); }

void DsEvaluator::velocity(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> xd) const {
  Vec xi = x, out(d_);
  shaped<false>(xi.data(), out.data(), nullptr);
  xd = out;
}

void DsEvaluator::velocity_jacobian(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> xd,
                                    Eigen::Ref<Eigen::MatrixXd> J) const {
  Vec xi = x, out(d_);
  Mat Jl(d_, d_);
  shaped<true>(xi.data(), out.data(), Jl.data());
  xd = out;
  J = Jl;
}

void DsEvaluator::gating(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> h) const {
  Vec xn = (x - target_) / scale_, diff(d_);
  double m = -std::numeric_limits<double>::infinity();
  for (int k = 0; k < K_; ++k) {
    diff = xn - mu_.col(k);
    double l = logc_(k) - 0.5 * diff.dot(inv_[k] * diff);
    if (!(l > -1e300)) l = -1e300;
    h(k) = l;
    m = std::max(m, l);
  }
  double s = 0.0;
  for (int k = 0; k < K_; ++k) {
    h(k) = std::exp(h(k) - m);
    s += h(k);
  }
  h /= s;
}

Eigen::VectorXd DsEvaluator::operator()(const Eigen::VectorXd& x) const {
  Eigen::VectorXd out(d_);
  velocity(x, out);
  return out;
}

Eigen::MatrixXd DsEvaluator::jacobian(const Eigen::VectorXd& x) const {
  Eigen::VectorXd f(d_);
  Eigen::MatrixXd J(d_, d_);
  velocity_jacobian(x, f, J);
  return J;
}

Eigen::MatrixXd DsEvaluator::velocities(const Eigen::MatrixXd& X) const {
  if (X.rows() != d_) throw Error("ds: points have " + std::to_string(X.rows()) + " rows, d = " + std::to_string(d_));
  Eigen::MatrixXd out(d_, X.cols());
  for (Eigen::Index j = 0; j < X.cols(); ++j) velocity(X.col(j).data(), out.col(j).data());
  return out;
}

namespace {

void step(const DsEvaluator& ds, Integrator integ, double h, Eigen::VectorXd& x, Eigen::VectorXd& k1,
          Eigen::VectorXd& k2, Eigen::VectorXd& k3, Eigen::VectorXd& k4, Eigen::VectorXd& tmp) {
  ds.velocity(x, k1);
  if (integ == Integrator::Euler) {
    x += h * k1;
    return;
  }
  tmp = x + 0.5 * h * k1;
  ds.velocity(tmp, k2);
  tmp = x + 0.5 * h * k2;
  ds.velocity(tmp, k3);
  tmp = x + h * k3;
  ds.velocity(tmp, k4);
  x += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

}  // namespace

Trajectory reproduce(const DsEvaluator& ds, const Eigen::VectorXd& x0, const ReproduceOptions& o) {
  const int d = ds.dim();
  if (x0.size() != d) throw Error("reproduce: start point has " + std::to_string(x0.size()) + " entries, d = " + std::to_string(d));
  if (!x0.allFinite()) throw Error("reproduce: start point is not finite");
  if (!(o.dt > 0) || !std::isfinite(o.dt)) throw Error("reproduce: dt must be > 0");
  if (!(o.max_time > 0) || !std::isfinite(o.max_time)) throw Error("reproduce: max_time must be > 0");
  if (!(o.tolerance >= 0)) throw Error("reproduce: tolerance must be >= 0");
  const long steps = static_cast<long>(std::ceil(o.max_time / o.dt - 1e-9));
  if (steps > 100000000L) throw Error("reproduce: max_time / dt exceeds 1e8 steps");
  std::vector<double> xs, vs;
  Trajectory tr;
  Eigen::VectorXd x = x0, k1(d), k2(d), k3(d), k4(d), tmp(d);
  for (long j = 0;; ++j) {
    const double t = j * o.dt;
    ds.velocity(x, k1);
    tr.t.push_back(t);
    xs.insert(xs.end(), x.data(), x.data() + d);
    vs.insert(vs.end(), k1.data(), k1.data() + d);
    if (o.tolerance > 0 && (x - ds.target()).norm() <= o.tolerance) {
      tr.converged = true;
      tr.time_to_converge = t;
      break;
    }
    if (j >= steps || !x.allFinite()) break;
    step(ds, o.integrator, o.dt, x, k1, k2, k3, k4, tmp);
  }
  const Eigen::Index n = static_cast<Eigen::Index>(tr.t.size());
  tr.x = Eigen::Map<Eigen::MatrixXd>(xs.data(), d, n);
  tr.xd = Eigen::Map<Eigen::MatrixXd>(vs.data(), d, n);
  return tr;
}

Trajectory reproduce_on_grid(const DsEvaluator& ds, const Eigen::VectorXd& x0, const std::vector<double>& t,
                             Integrator integ) {
  const int d = ds.dim();
  if (x0.size() != d) throw Error("reproduce_on_grid: start point has wrong size");
  if (t.empty()) throw Error("reproduce_on_grid: empty time grid");
  Trajectory tr;
  tr.t = t;
  const Eigen::Index n = static_cast<Eigen::Index>(t.size());
  tr.x.resize(d, n);
  tr.xd.resize(d, n);
  Eigen::VectorXd x = x0, k1(d), k2(d), k3(d), k4(d), tmp(d), v(d);
  for (Eigen::Index j = 0; j < n; ++j) {
    tr.x.col(j) = x;
    ds.velocity(x, v);
    tr.xd.col(j) = v;
    if (j + 1 < n) step(ds, integ, t[j + 1] - t[j], x, k1, k2, k3, k4, tmp);
  }
  return tr;
}

}  // namespace pbd::seds
