// SEDS optimisation problem: parametrisations, costs with exact gradients, stability constraints.
// See pbd/seds/seds.hpp for the parametrisations. Notation: D = joint dimension (2d for the likelihood,
// d for MSE), T = number of points. All per-point work is done on preallocated d×T / D×T / K×T buffers.
#include "pbd/seds/seds.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <vector>

namespace pbd::seds {
namespace {

constexpr double kLog2Pi = 1.8378770664093454835606594728112;

int tri(int n) { return n * (n + 1) / 2; }

// Lower-triangular n×n matrix (incl. diagonal) ↔ packed column-major lower entries.
void unpack_lower(const double* p, int n, Eigen::MatrixXd& L) {
  L.setZero(n, n);
  for (int j = 0; j < n; ++j)
    for (int i = j; i < n; ++i) L(i, j) = *p++;
}
void pack_lower(const Eigen::MatrixXd& L, int n, double* p) {
  for (int j = 0; j < n; ++j)
    for (int i = j; i < n; ++i) *p++ = L(i, j);
}
// Covariance factors use a log-diagonal: L_ii = exp(p_ii) (positive, scale-invariant conditioning).
void unpack_chol(const double* p, int n, Eigen::MatrixXd& L) {
  L.setZero(n, n);
  for (int j = 0; j < n; ++j)
    for (int i = j; i < n; ++i) {
      L(i, j) = i == j ? std::exp(*p) : *p;
      ++p;
    }
}
void pack_chol(const Eigen::MatrixXd& L, int n, double* p) {
  for (int j = 0; j < n; ++j)
    for (int i = j; i < n; ++i) *p++ = i == j ? std::log(L(i, j)) : L(i, j);
}
// Gradient w.r.t. the packed factor from dJ/dL (full n×n) and L: diagonal entries get the factor L_ii.
void pack_chol_grad(const Eigen::MatrixXd& dL, const Eigen::MatrixXd& L, int n, double* p) {
  for (int j = 0; j < n; ++j)
    for (int i = j; i < n; ++i) *p++ = i == j ? dL(i, j) * L(i, j) : dL(i, j);
}
// Strictly upper n×n matrix ↔ packed column-major strict-upper entries.
void unpack_strict_upper(const double* p, int n, Eigen::MatrixXd& S) {
  S.setZero(n, n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < j; ++i) S(i, j) = *p++;
}
void pack_strict_upper(const Eigen::MatrixXd& S, int n, double* p) {
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < j; ++i) *p++ = S(i, j);
}

// Lower Cholesky factor of S with its eigenvalues clamped to at least `floor` (S symmetrised first).
Eigen::MatrixXd chol_clamped(const Eigen::MatrixXd& S, double floor) {
  Eigen::MatrixXd Ss = 0.5 * (S + S.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Ss);
  Eigen::VectorXd ev = es.eigenvalues().cwiseMax(floor);
  Eigen::MatrixXd R = es.eigenvectors() * ev.asDiagonal() * es.eigenvectors().transpose();
  R = 0.5 * (R + R.transpose());
  Eigen::LLT<Eigen::MatrixXd> llt(R);
  return llt.matrixL();
}

// Largest eigenvalue of a symmetric matrix and its unit eigenvector.
double lambda_max(const Eigen::MatrixXd& B, Eigen::VectorXd* v) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(B, v ? Eigen::ComputeEigenvectors : Eigen::EigenvaluesOnly);
  const int n = static_cast<int>(B.rows());
  if (v) *v = es.eigenvectors().col(n - 1);
  return es.eigenvalues()(n - 1);
}

// ---- fused per-point passes for d = 2 and 3 (fixed-size inner loops; one pass over the data, no K×T buffers) ----
// Phi: NF×T column-major data features (point t's features contiguous), Th: K×NF row-major (row k = Θ_k), Mom: NF×K
// column-major moments Σ_t w_kt φ_t, w: K scratch. Mathematically the same as the GEMM form of Impl::evaluate.

// A component whose log-weight at a point is more than 40 below the point's largest has a weight below e⁻⁴⁰ ≈ 4e-18
// of it: less than the rounding of the sum (2⁻⁵³ ≈ 1.1e-16) for K < 25. The passes take it as 0 (no exp, no moment
// update): most points of a fitted mixture have one or two components that matter, so this saves most of the exps
// (and the slow path of exp for the far components whose weights underflow) and of the moment updates.
constexpr double kNegligibleLogit = -40.0;

// Likelihood: J·T = −Σ_t log Σ_k exp(Θ_k·φ_t); with grad, Mom = Σ_t γ_kt φ_t (γ the responsibilities).
template <int NF>
double lik_pass(const double* Phi, int T, const double* Th, int K, double* Mom, double* w, bool grad) {
  double sum = 0.0;
  if (grad) std::fill(Mom, Mom + static_cast<std::size_t>(NF) * K, 0.0);
  for (int t = 0; t < T; ++t) {
    const double* ph = Phi + static_cast<std::size_t>(t) * NF;
    double amax = -std::numeric_limits<double>::infinity();
    for (int k = 0; k < K; ++k) {
      const double* th = Th + static_cast<std::size_t>(k) * NF;
      double a = 0.0;
      for (int i = 0; i < NF; ++i) a += th[i] * ph[i];
      w[k] = a;
      amax = a > amax ? a : amax;
    }
    double s = 0.0;
    for (int k = 0; k < K; ++k) {
      const double z = w[k] - amax;
      w[k] = z <= kNegligibleLogit ? 0.0 : std::exp(z);  // a NaN logit stays NaN (the cost is then not finite)
      s += w[k];
    }
    sum += amax + std::log(s);
    if (!grad) continue;
    const double inv = 1.0 / s;
    for (int k = 0; k < K; ++k) {
      if (w[k] == 0.0) continue;
      const double g = w[k] * inv;
      double* m = Mom + static_cast<std::size_t>(k) * NF;
      for (int i = 0; i < NF; ++i) m[i] += g * ph[i];
    }
  }
  return -sum;
}

// MSE: J·T = ½ Σ_t ‖Σ_k h_kt A_k x_t − v_t‖², h = softmax_k(Θ_k·φ_t). With grad: GA (d²×K column-major) = Σ_t h_kt e_t x_tᵀ
// (entry i + d·j) and Mom = Σ_t β_kt φ_t, β_kt = h_kt (e_tᵀA_k x_t − Σ_l h_lt e_tᵀA_l x_t) = ∂(J·T)/∂a_kt.
template <int d, int NF>
double mse_pass(const double* Phi, const double* X, const double* V, int T, const double* Th, const double* A, int K,
                double* Mom, double* GA, double* w, double* y, bool grad) {
  double sum = 0.0;
  if (grad) {
    std::fill(Mom, Mom + static_cast<std::size_t>(NF) * K, 0.0);
    std::fill(GA, GA + static_cast<std::size_t>(d * d) * K, 0.0);
  }
  for (int t = 0; t < T; ++t) {
    const double* ph = Phi + static_cast<std::size_t>(t) * NF;
    const double* x = X + static_cast<std::size_t>(t) * d;
    const double* v = V + static_cast<std::size_t>(t) * d;
    double amax = -std::numeric_limits<double>::infinity();
    for (int k = 0; k < K; ++k) {
      const double* th = Th + static_cast<std::size_t>(k) * NF;
      double a = 0.0;
      for (int i = 0; i < NF; ++i) a += th[i] * ph[i];
      w[k] = a;
      amax = a > amax ? a : amax;
    }
    double s = 0.0;
    for (int k = 0; k < K; ++k) {
      const double z = w[k] - amax;
      w[k] = z <= kNegligibleLogit ? 0.0 : std::exp(z);  // a NaN logit stays NaN (the cost is then not finite)
      s += w[k];
    }
    const double inv = 1.0 / s;
    double f[d] = {};
    for (int k = 0; k < K; ++k) {
      w[k] *= inv;  // h_kt
      const double* Ak = A + static_cast<std::size_t>(k) * d * d;  // column-major d×d
      double* yk = y + static_cast<std::size_t>(k) * d;
      for (int i = 0; i < d; ++i) {
        double acc = 0.0;
        for (int j = 0; j < d; ++j) acc += Ak[i + d * j] * x[j];
        yk[i] = acc;
        f[i] += w[k] * acc;
      }
    }
    double e[d], ee = 0.0;
    for (int i = 0; i < d; ++i) {
      e[i] = f[i] - v[i];
      ee += e[i] * e[i];
    }
    sum += 0.5 * ee;
    if (!grad) continue;
    double cbar = 0.0;
    for (int k = 0; k < K; ++k) {
      const double* yk = y + static_cast<std::size_t>(k) * d;
      double c = 0.0;
      for (int i = 0; i < d; ++i) c += e[i] * yk[i];
      y[static_cast<std::size_t>(K) * d + k] = c;  // coef_k (scratch after the K·d products)
      cbar += w[k] * c;
    }
    for (int k = 0; k < K; ++k) {
      const double h = w[k];
      if (h == 0.0) continue;
      const double beta = h * (y[static_cast<std::size_t>(K) * d + k] - cbar);
      double* m = Mom + static_cast<std::size_t>(k) * NF;
      for (int i = 0; i < NF; ++i) m[i] += beta * ph[i];
      double* g = GA + static_cast<std::size_t>(k) * d * d;
      for (int j = 0; j < d; ++j) {
        const double hx = h * x[j];
        for (int i = 0; i < d; ++i) g[i + d * j] += hx * e[i];
      }
    }
  }
  return sum;
}

}  // namespace

struct SedsProblem::Impl {
  // One component, decoded from θ.
  struct Comp {
    double log_prior = 0;
    Eigen::VectorXd mu;    // d
    Eigen::MatrixXd L;     // lower factor: joint (D×D) for Likelihood+Constraint/Lyapunov, else L_ξ (d×d)
    Eigen::MatrixXd M, S, N;  // Parametrised factors (N: likelihood only)
    Eigen::MatrixXd A;     // d×d
    Eigen::MatrixXd Sx, Sx_inv;  // d×d position covariance and its inverse
    Eigen::MatrixXd Sig;   // D×D covariance used in the cost (joint or position)
    Eigen::VectorXd m;     // D mean used in the cost
    Eigen::MatrixXd Prec;  // D×D inverse of Sig (filled by evaluate)
  };

  int d = 0, K = 0, D = 0, T = 0;
  Objective obj = Objective::Likelihood;
  StabilityMode mode = StabilityMode::Constraint;
  ConstraintForm form = ConstraintForm::Eigenvalue;
  double margin = 1e-4, eps = 1e-6, epsA = 5e-5;
  // Layout of θ: K blocks of nc values, then the global Lyapunov Q.
  int nc = 0, off_L = 0, off_M = 0, off_S = 0, off_N = 0, off_A = 0, off_Q = 0, n = 0;
  bool joint_chol = false;  // Likelihood with the full joint Cholesky
  // Data.
  Eigen::MatrixXd X, V, Z;  // d×T, d×T, D×T (Z = [X; V] for Likelihood, = X for Mse)
  Eigen::VectorXd target;
  double scale = 1.0;
  std::string units, frame;
  // Workspace. The cost pass is written as two GEMMs over precomputed data features
  // Φ = [1; z; z_i z_j (i ≤ j, column-major lower)] (nf×T, one column per point, built once):
  //   log π_k N(z; m_k, Σ_k) = Θ_k · φ(z)   (Θ: K×nf, from the per-component quantities, once per evaluation)
  //   Σ_t w_kt φ(z_t) = (Φ wᵀ)_k            (count, first and second moments of any weights w)
  // so every per-point operation is a vectorised array expression or a blocked matrix product, with no
  // allocation (all buffers are sized in the constructor) and no per-component pass over the data.
  std::vector<Comp> comps;
  Eigen::MatrixXd P, Q, P0;
  int nf = 0;
  Eigen::MatrixXd Phi;         // nf×T features of Z
  Eigen::MatrixXd Theta;       // K×nf
  Eigen::MatrixXd Mom;         // nf×K moments
  Eigen::MatrixXd logw, resp;  // K×T
  Eigen::RowVectorXd colmax, colsum, cbar;
  Eigen::MatrixXd AS, AXall;   // (K·d)×d stacked A_k, (K·d)×T their products with X (Mse)
  Eigen::MatrixXd EX, GA;      // d²×T products e_i x_j, d²×K their weighted sums (Mse)
  Eigen::MatrixXd F, E;        // d×T
  Eigen::MatrixXd coef;        // K×T
  Eigen::MatrixXd IdD, S2, Pm_tmp;  // D×D
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> ThetaRM;  // Θ row-major (fused passes)
  Eigen::MatrixXd Astack;      // d×(K·d): A_k side by side (fused MSE pass)
  Eigen::VectorXd wbuf, ybuf;  // K and K·(d + 1) scratch of the fused passes
  Eigen::VectorXd s1, Pmu;     // D
  Eigen::LLT<Eigen::MatrixXd> llt;

  static void make_features(const Eigen::MatrixXd& Zin, Eigen::MatrixXd& out) {
    const int Dz = static_cast<int>(Zin.rows());
    out.resize(1 + Dz + tri(Dz), Zin.cols());
    out.row(0).setOnes();
    out.middleRows(1, Dz) = Zin;
    int r = 1 + Dz;
    for (int j = 0; j < Dz; ++j)
      for (int i = j; i < Dz; ++i) out.row(r++) = Zin.row(i).cwiseProduct(Zin.row(j));
  }
  // Row k of Θ for log(π N(z; m, Prec⁻¹)) = c − ½ mᵀ Prec m + (Prec m)ᵀ z − ½ Σ_i Prec_ii z_i² − Σ_{i<j} Prec_ij z_i z_j.
  void theta_row(int k, const Eigen::VectorXd& m, const Eigen::MatrixXd& Prec, double c) {
    Pmu.noalias() = Prec * m;
    Theta(k, 0) = c - 0.5 * m.dot(Pmu);
    for (int i = 0; i < D; ++i) Theta(k, 1 + i) = Pmu[i];
    int r = 1 + D;
    for (int j = 0; j < D; ++j)
      for (int i = j; i < D; ++i) Theta(k, r++) = i == j ? -0.5 * Prec(i, i) : -Prec(i, j);
  }
  // From moments (count n, Σ w z, Σ w z zᵀ in Mom.col(k)) to centred ones about m: s1 = Σ w (z − m),
  // S2 = Σ w (z − m)(z − m)ᵀ. Returns n.
  double centred_moments(int k, const Eigen::VectorXd& m) {
    const double nk = Mom(0, k);
    int r = 1 + D;
    for (int j = 0; j < D; ++j)
      for (int i = j; i < D; ++i) { S2(i, j) = Mom(r, k); S2(j, i) = Mom(r, k); ++r; }
    s1 = Mom.col(k).segment(1, D);
    S2.noalias() -= s1 * m.transpose();
    S2.noalias() -= m * s1.transpose();
    S2.noalias() += nk * (m * m.transpose());
    s1 -= nk * m;
    return nk;
  }

  void layout() {
    nc = 1 + d;
    off_L = nc;
    const bool lik = obj == Objective::Likelihood;
    const bool par = mode == StabilityMode::Parametrised;
    joint_chol = lik && !par;
    if (joint_chol) {
      nc += tri(2 * d);
    } else {
      nc += tri(d);
      if (par) {
        off_M = nc; nc += tri(d);
        off_S = nc; nc += d * (d - 1) / 2;
        if (lik) { off_N = nc; nc += tri(d); }
      } else {
        off_A = nc; nc += d * d;
      }
    }
    off_Q = K * nc;
    n = off_Q + (mode == StabilityMode::Lyapunov ? tri(d) : 0);
    D = lik ? 2 * d : d;
  }

  void decode(const Eigen::VectorXd& th, std::vector<Comp>& cs, Eigen::MatrixXd& Pout) const {
    cs.resize(K);
    double wmax = -std::numeric_limits<double>::infinity();
    for (int k = 0; k < K; ++k) wmax = std::max(wmax, th[k * nc]);
    double s = 0;
    for (int k = 0; k < K; ++k) s += std::exp(th[k * nc] - wmax);
    const double lse = wmax + std::log(s);
    const Eigen::MatrixXd Id = Eigen::MatrixXd::Identity(d, d);
    for (int k = 0; k < K; ++k) {
      const double* p = th.data() + k * nc;
      Comp& c = cs[k];
      c.log_prior = p[0] - lse;
      c.mu = Eigen::Map<const Eigen::VectorXd>(p + 1, d);
      if (joint_chol) {
        unpack_chol(p + off_L, D, c.L);
        c.Sig.noalias() = c.L * c.L.transpose();
        c.Sig.diagonal().array() += eps;
        c.Sx = c.Sig.topLeftCorner(d, d);
        c.Sx_inv = c.Sx.llt().solve(Id);
        c.A.noalias() = c.Sig.bottomLeftCorner(d, d) * c.Sx_inv;
      } else {
        unpack_chol(p + off_L, d, c.L);
        c.Sx.noalias() = c.L * c.L.transpose();
        c.Sx.diagonal().array() += eps;
        c.Sx_inv = c.Sx.llt().solve(Id);
        if (mode == StabilityMode::Parametrised) {
          unpack_lower(p + off_M, d, c.M);
          unpack_strict_upper(p + off_S, d, c.S);
          c.A.noalias() = -(c.M * c.M.transpose());
          c.A.diagonal().array() -= epsA;
          c.A += c.S - c.S.transpose();
        } else {
          c.A = Eigen::Map<const Eigen::MatrixXd>(p + off_A, d, d);
        }
        if (obj == Objective::Likelihood) {  // Parametrised likelihood: build the joint
          unpack_chol(p + off_N, d, c.N);
          c.Sig.resize(D, D);
          c.Sig.topLeftCorner(d, d) = c.Sx;
          c.Sig.bottomLeftCorner(d, d).noalias() = c.A * c.Sx;
          c.Sig.topRightCorner(d, d) = c.Sig.bottomLeftCorner(d, d).transpose();
          c.Sig.bottomRightCorner(d, d).noalias() = c.Sig.bottomLeftCorner(d, d) * c.A.transpose();
          c.Sig.bottomRightCorner(d, d).noalias() += c.N * c.N.transpose();
          c.Sig.bottomRightCorner(d, d).diagonal().array() += eps;
        } else {
          c.Sig = c.Sx;
        }
      }
      c.m.resize(D);
      c.m.head(d) = c.mu;
      if (D > d) c.m.tail(d).noalias() = c.A * c.mu;
    }
    if (mode == StabilityMode::Lyapunov) {
      Eigen::MatrixXd Qm;
      unpack_chol(th.data() + off_Q, d, Qm);
      Eigen::MatrixXd P0m = Qm * Qm.transpose();
      P0m.diagonal().array() += eps;
      Pout = (d / P0m.trace()) * P0m;
    } else {
      Pout = Eigen::MatrixXd::Identity(d, d);
    }
  }

  // Chain rule from the "natural" gradients of component k — w.r.t. the cost mean m (D: g_m), the cost
  // covariance Sig (D×D, symmetric: G) and A (d×d: gA) — to its parameters (μ and factor entries).
  void backprop(const Comp& c, const Eigen::VectorXd& g_m, const Eigen::MatrixXd& G, const Eigen::MatrixXd& gA_in,
                double* out) const {
    Eigen::VectorXd gmu = g_m.head(d);
    Eigen::MatrixXd gA = gA_in;
    if (D > d) {
      const Eigen::VectorXd gmv = g_m.tail(d);
      gmu.noalias() += c.A.transpose() * gmv;
      gA.noalias() += gmv * c.mu.transpose();
    }
    Eigen::Map<Eigen::VectorXd>(out + 1, d) = gmu;
    if (joint_chol) {
      Eigen::MatrixXd H = G;
      const Eigen::MatrixXd gAS = gA * c.Sx_inv;
      H.bottomLeftCorner(d, d) += gAS;
      H.topLeftCorner(d, d).noalias() -= c.A.transpose() * gAS;
      const Eigen::MatrixXd dL = (H + H.transpose()) * c.L;
      pack_chol_grad(dL, c.L, D, out + off_L);
      return;
    }
    Eigen::MatrixXd Hx;
    if (obj == Objective::Likelihood) {  // Parametrised likelihood
      const Eigen::MatrixXd Gxx = G.topLeftCorner(d, d), Gvx = G.bottomLeftCorner(d, d),
                            Gvv = G.bottomRightCorner(d, d);
      gA.noalias() += 2.0 * Gvx * c.Sx;
      gA.noalias() += 2.0 * Gvv * c.A * c.Sx;
      Hx = Gxx;
      Hx.noalias() += 2.0 * c.A.transpose() * Gvx;
      Hx.noalias() += c.A.transpose() * Gvv * c.A;
      const Eigen::MatrixXd dN = (Gvv + Gvv.transpose()) * c.N;
      pack_chol_grad(dN, c.N, d, out + off_N);
    } else {
      Hx = G;
    }
    const Eigen::MatrixXd dL = (Hx + Hx.transpose()) * c.L;
    pack_chol_grad(dL, c.L, d, out + off_L);
    if (mode == StabilityMode::Parametrised) {
      const Eigen::MatrixXd dM = -(gA + gA.transpose()) * c.M;
      pack_lower(dM, d, out + off_M);
      const Eigen::MatrixXd dS = gA - gA.transpose();
      pack_strict_upper(dS, d, out + off_S);
    } else {
      Eigen::Map<Eigen::MatrixXd>(out + off_A, d, d) = gA;
    }
  }

  // d = 2, 3: the fused passes, then the same per-component chain rule as the GEMM form.
  double evaluate_fused(Eigen::VectorXd* grad) {
    const double invT = 1.0 / T;
    ThetaRM = Theta;  // row-major copy: row k contiguous
    const bool g = grad != nullptr;
    double J;
    if (obj == Objective::Likelihood) {
      J = (d == 2 ? lik_pass<15>(Phi.data(), T, ThetaRM.data(), K, Mom.data(), wbuf.data(), g)
                  : lik_pass<28>(Phi.data(), T, ThetaRM.data(), K, Mom.data(), wbuf.data(), g)) * invT;
      if (!std::isfinite(J)) return std::numeric_limits<double>::infinity();
      if (!g) return J;
      grad->setZero(n);
      likelihood_gradient(*grad);
      return J;
    }
    for (int k = 0; k < K; ++k) Astack.middleCols(k * d, d) = comps[k].A;
    J = (d == 2 ? mse_pass<2, 6>(Phi.data(), X.data(), V.data(), T, ThetaRM.data(), Astack.data(), K, Mom.data(), GA.data(),
                                 wbuf.data(), ybuf.data(), g)
                : mse_pass<3, 10>(Phi.data(), X.data(), V.data(), T, ThetaRM.data(), Astack.data(), K, Mom.data(), GA.data(),
                                  wbuf.data(), ybuf.data(), g)) * invT;
    if (!std::isfinite(J)) return std::numeric_limits<double>::infinity();
    if (!g) return J;
    grad->setZero(n);
    Mom *= invT;  // the passes sum over points; the chain rule below expects ∂J/∂a = β/T
    mse_gradient(*grad);
    return J;
  }

  // ∂J/∂θ of the likelihood from Mom = Σ_t γ_kt φ_t (count, first and second moments of the responsibilities).
  void likelihood_gradient(Eigen::VectorXd& grad) {
    const double invT = 1.0 / T;
    Eigen::VectorXd g_m(D);
    Eigen::MatrixXd G(D, D);
    const Eigen::MatrixXd gA0 = Eigen::MatrixXd::Zero(d, d);
    for (int k = 0; k < K; ++k) {
      const Comp& c = comps[k];
      const double nk = centred_moments(k, c.m);
      double* out = grad.data() + k * nc;
      out[0] = std::exp(c.log_prior) - nk * invT;
      g_m.noalias() = (-invT) * (c.Prec * s1);
      G.noalias() = c.Prec * S2 * c.Prec;
      G -= nk * c.Prec;
      G *= -0.5 * invT;
      backprop(c, g_m, G, gA0, out);
    }
  }

  // ∂J/∂θ of the MSE from Mom = Σ_t β_kt φ_t / T and GA = Σ_t h_kt e_t x_tᵀ (unscaled).
  void mse_gradient(Eigen::VectorXd& grad) {
    const double invT = 1.0 / T;
    Eigen::VectorXd g_m(d);
    Eigen::MatrixXd G(d, d), gA(d, d);
    for (int k = 0; k < K; ++k) {
      const Comp& c = comps[k];
      double* out = grad.data() + k * nc;
      const double bk = centred_moments(k, c.mu);
      out[0] = bk;
      gA = invT * Eigen::Map<const Eigen::MatrixXd>(GA.col(k).data(), d, d);
      g_m.noalias() = c.Prec * s1;
      G.noalias() = c.Prec * S2 * c.Prec;
      G -= bk * c.Prec;
      G *= 0.5;
      backprop(c, g_m, G, gA, out);
    }
  }

  double evaluate(const Eigen::VectorXd& th, Eigen::VectorXd* grad) {
    decode(th, comps, P);
    // Θ from the per-component quantities: log-weights a_kt = log π_k + log N(z_t; m_k, Σ_k) = (Θ Φ)_kt.
    for (int k = 0; k < K; ++k) {
      Comp& c = comps[k];
      llt.compute(c.Sig);
      if (llt.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
      const Eigen::MatrixXd& Lc = llt.matrixLLT();
      double logdet = 0;
      for (int i = 0; i < D; ++i) logdet += 2.0 * std::log(Lc(i, i));
      c.Prec = IdD;
      llt.solveInPlace(c.Prec);
      theta_row(k, c.m, c.Prec, c.log_prior - 0.5 * logdet - 0.5 * D * kLog2Pi);
    }
    if (d == 2 || d == 3) return evaluate_fused(grad);
    logw.noalias() = Theta * Phi;
    colmax = logw.colwise().maxCoeff();
    resp = logw;
    resp.rowwise() -= colmax;
    resp.array() = resp.array().exp();  // contiguous: vectorised exp
    colsum = resp.colwise().sum();
    const double invT = 1.0 / T;
    if (obj == Objective::Likelihood) {
      const double J = -(colmax.sum() + colsum.array().log().sum()) * invT;  // log-sum-exp per point
      if (!std::isfinite(J)) return std::numeric_limits<double>::infinity();
      if (!grad) return J;
      grad->setZero(n);
      resp.array().rowwise() /= colsum.array();  // responsibilities γ_kt
      Mom.noalias() = Phi * resp.transpose();     // Σ_t γ_kt φ(z_t), all k at once
      likelihood_gradient(*grad);
      return J;
    }
    // MSE: h = softmax(a); f_t = Σ_k h_kt A_k x_t.
    resp.array().rowwise() /= colsum.array();
    for (int k = 0; k < K; ++k) AS.middleRows(k * d, d) = comps[k].A;
    AXall.noalias() = AS * X;
    F.setZero();
    for (int k = 0; k < K; ++k) F.array() += AXall.middleRows(k * d, d).array().rowwise() * resp.row(k).array();
    E = F - V;
    const double J = 0.5 * invT * E.squaredNorm();
    if (!std::isfinite(J)) return std::numeric_limits<double>::infinity();
    if (!grad) return J;
    grad->setZero(n);
    for (int k = 0; k < K; ++k)
      coef.row(k) = (E.array() * AXall.middleRows(k * d, d).array()).colwise().sum() * invT;
    cbar = (coef.array() * resp.array()).colwise().sum();
    coef = (coef.rowwise() - cbar).cwiseProduct(resp);  // β_kt = ∂J/∂a_kt
    for (int j = 0; j < d; ++j)
      for (int i = 0; i < d; ++i) EX.row(i + d * j) = E.row(i).cwiseProduct(X.row(j));
    GA.noalias() = EX * resp.transpose();    // Σ_t h_kt e_t x_tᵀ, all k
    Mom.noalias() = Phi * coef.transpose();  // Σ_t β_kt φ(x_t), all k
    mse_gradient(*grad);
    return J;
  }

  // Stability matrix of component k: A + Aᵀ or AᵀP + PA.
  Eigen::MatrixXd stab_matrix(const Comp& c, const Eigen::MatrixXd& Pm) const {
    if (mode == StabilityMode::Lyapunov) {
      Eigen::MatrixXd B = c.A.transpose() * Pm;
      return B + B.transpose();
    }
    return c.A + c.A.transpose();
  }

  int num_constraints() const {
    if (mode == StabilityMode::Parametrised) return 0;
    return form == ConstraintForm::Minors ? K * d : K;
  }

  void constraints(const Eigen::VectorXd& th, Eigen::VectorXd& cval, Eigen::MatrixXd* jac) const {
    const int m = num_constraints();
    cval.resize(m);
    if (jac) jac->setZero(m, n);
    if (m == 0) return;
    std::vector<Comp> cs;
    Eigen::MatrixXd Pm;
    decode(th, cs, Pm);
    Eigen::VectorXd v;
    const Eigen::VectorXd g_m0 = Eigen::VectorXd::Zero(D);
    const Eigen::MatrixXd G0 = Eigen::MatrixXd::Zero(D, D);
    Eigen::MatrixXd Qm, P0m;
    double tau = 1.0;
    if (mode == StabilityMode::Lyapunov) {
      unpack_chol(th.data() + off_Q, d, Qm);
      P0m = Qm * Qm.transpose();
      P0m.diagonal().array() += eps;
      tau = P0m.trace();
    }
    const bool minors = form == ConstraintForm::Minors;
    const int per = minors ? d : 1;
    Eigen::MatrixXd GB(d, d);
    for (int k = 0; k < K; ++k) {
      const Comp& c = cs[k];
      Eigen::MatrixXd B = stab_matrix(c, Pm);
      for (int i = 0; i < per; ++i) {
        const int r = k * per + i;
        // GB = ∂c_r/∂B (symmetric d×d).
        if (!minors) {
          cval[r] = lambda_max(B, jac ? &v : nullptr) + margin;
          if (!jac) continue;
          GB.noalias() = v * v.transpose();
        } else {
          // Leading i'×i' block (i' = i + 1) of B + δI: c = −σ det(Bi) / ρ^{i'/2}, ρ = ‖Bi‖²_F/i' + 1,
          // σ = (−1)^{i'}; ∂c/∂Bi = −(σ/ρ^{i'/2}) (adj(Bi)ᵀ − det(Bi) Bi / ρ).
          const int ni = i + 1;
          Eigen::MatrixXd Bi = B.topLeftCorner(ni, ni);
          Bi.diagonal().array() += margin;
          const double det = ni == 1 ? Bi(0, 0) : Bi.determinant();
          const double rho = Bi.squaredNorm() / ni + 1.0;
          const double sigma = (ni % 2 == 0) ? 1.0 : -1.0;
          const double sc = std::pow(rho, -0.5 * ni);
          cval[r] = -sigma * det * sc;
          if (!jac) continue;
          Eigen::MatrixXd cof(ni, ni);  // cofactor matrix = adj(Bi)ᵀ, by minors (valid at singular Bi)
          if (ni == 1) {
            cof(0, 0) = 1.0;
          } else {
            Eigen::MatrixXd sub(ni - 1, ni - 1);
            for (int a = 0; a < ni; ++a)
              for (int b = 0; b < ni; ++b) {
                for (int p = 0, pp = 0; p < ni; ++p) {
                  if (p == a) continue;
                  for (int q = 0, qq = 0; q < ni; ++q) {
                    if (q == b) continue;
                    sub(pp, qq++) = Bi(p, q);
                  }
                  ++pp;
                }
                cof(a, b) = ((a + b) % 2 ? -1.0 : 1.0) * (ni == 2 ? sub(0, 0) : sub.determinant());
              }
          }
          GB.setZero();
          GB.topLeftCorner(ni, ni) = (-sigma * sc) * (cof - (det / rho) * Bi);
          GB = 0.5 * (GB + GB.transpose());
        }
        Eigen::VectorXd row = Eigen::VectorXd::Zero(n);
        Eigen::MatrixXd gA;
        if (mode == StabilityMode::Lyapunov) {  // B = AᵀP + PA: ∂/∂A = 2 P GB, ∂/∂P ≅ 2 GB Aᵀ (symmetrised below)
          gA = 2.0 * Pm * GB;
          const Eigen::MatrixXd gP = 2.0 * GB * c.A.transpose();
          Eigen::MatrixXd H = (d / tau) * gP;
          H.diagonal().array() -= (d / (tau * tau)) * gP.cwiseProduct(P0m).sum();
          const Eigen::MatrixXd dQ = (H + H.transpose()) * Qm;
          pack_chol_grad(dQ, Qm, d, row.data() + off_Q);
        } else {
          gA = 2.0 * GB;
        }
        backprop(c, g_m0, G0, gA, row.data() + k * nc);
        row[k * nc] = 0.0;
        jac->row(r) = row.transpose();
      }
    }
  }
};

SedsProblem::SedsProblem(const TrainingSet& data, Objective objective, StabilityMode mode, int k, double margin,
                         double eps, ConstraintForm form)
    : impl_(std::make_unique<Impl>()) {
  const int d = data.dim(), T = data.size();
  if (d < 1 || T < 1)
    throw Error("SEDS: empty training set (d = " + std::to_string(d) + ", T = " + std::to_string(T) + ")");
  if (data.xd.rows() != d || data.xd.cols() != T)
    throw Error("SEDS: training velocities are " + std::to_string(data.xd.rows()) + "×" +
                std::to_string(data.xd.cols()) + ", positions " + std::to_string(d) + "×" + std::to_string(T));
  if (!data.x.allFinite() || !data.xd.allFinite()) throw Error("SEDS: training set contains NaN or Inf");
  if (k < 1) throw Error("SEDS: number of components K = " + std::to_string(k) + " must be ≥ 1");
  if (!(margin > 0) || !(eps > 0)) throw Error("SEDS: margin and covariance regularisation must be > 0");
  Impl& I = *impl_;
  I.d = d; I.K = k; I.T = T; I.obj = objective; I.mode = mode; I.margin = margin; I.eps = eps; I.form = form;
  I.epsA = 0.5 * margin;
  I.layout();
  I.X = data.x; I.V = data.xd;
  if (objective == Objective::Likelihood) {
    I.Z.resize(2 * d, T);
    I.Z << data.x, data.xd;
  } else {
    I.Z = data.x;
  }
  I.target = data.target; I.scale = data.scale; I.units = data.units; I.frame = data.frame;
  I.logw.resize(k, T); I.resp.resize(k, T); I.coef.resize(k, T);
  Impl::make_features(I.Z, I.Phi);
  I.nf = static_cast<int>(I.Phi.rows());
  I.Theta.resize(k, I.nf); I.Mom.resize(I.nf, k);
  I.IdD = Eigen::MatrixXd::Identity(I.D, I.D); I.S2.resize(I.D, I.D); I.s1.resize(I.D); I.Pmu.resize(I.D);
  I.llt = Eigen::LLT<Eigen::MatrixXd>(I.D);
  I.F.resize(d, T); I.E.resize(d, T);
  if (objective == Objective::Mse) {
    I.AS.resize(k * d, d); I.AXall.resize(k * d, T); I.EX.resize(d * d, T); I.GA.resize(d * d, k);
  }
  I.ThetaRM.resize(k, I.nf);
  I.Astack.resize(d, k * d);
  I.wbuf.resize(k);
  I.ybuf.resize(k * (d + 1));
}
SedsProblem::~SedsProblem() = default;
SedsProblem::SedsProblem(SedsProblem&&) noexcept = default;
SedsProblem& SedsProblem::operator=(SedsProblem&&) noexcept = default;

int SedsProblem::num_parameters() const { return impl_->n; }
int SedsProblem::num_constraints() const { return impl_->num_constraints(); }
ConstraintForm SedsProblem::constraint_form() const { return impl_->form; }
int SedsProblem::k() const { return impl_->K; }
int SedsProblem::dim() const { return impl_->d; }
Objective SedsProblem::objective() const { return impl_->obj; }
StabilityMode SedsProblem::mode() const { return impl_->mode; }

Eigen::VectorXd SedsProblem::pack(const Gmm& g, const Eigen::MatrixXd& Pin) const {
  const Impl& I = *impl_;
  const int d = I.d;
  if (g.dim() != 2 * d || g.k() != I.K || static_cast<int>(g.covs.size()) != I.K || g.priors.size() != I.K)
    throw Error("SEDS: initial GMM must have K = " + std::to_string(I.K) + " components over [x; xd] of dimension " +
                std::to_string(2 * d) + " (got K = " + std::to_string(g.k()) + ", dimension " +
                std::to_string(g.dim()) + ")");
  Eigen::VectorXd th = Eigen::VectorXd::Zero(I.n);
  const double floor = 1e-3 * I.eps;
  for (int k = 0; k < I.K; ++k) {
    double* p = th.data() + k * I.nc;
    if (!(g.priors[k] > 0)) throw Error("SEDS: initial GMM prior " + std::to_string(k) + " is not positive");
    p[0] = std::log(g.priors[k]);
    Eigen::Map<Eigen::VectorXd>(p + 1, d) = g.means.col(k).head(d);
    const Eigen::MatrixXd& S = g.covs[k];
    if (S.rows() != 2 * d || S.cols() != 2 * d || !S.allFinite())
      throw Error("SEDS: initial GMM covariance " + std::to_string(k) + " is not a finite " + std::to_string(2 * d) +
                  "×" + std::to_string(2 * d) + " matrix");
    Eigen::MatrixXd Sreg = S;
    Sreg.diagonal().array() -= I.eps;
    if (I.joint_chol) {
      pack_chol(chol_clamped(Sreg, floor), 2 * d, p + I.off_L);
      continue;
    }
    const Eigen::MatrixXd Sx = S.topLeftCorner(d, d);
    const Eigen::MatrixXd A = S.bottomLeftCorner(d, d) * Sx.inverse();
    pack_chol(chol_clamped(Sreg.topLeftCorner(d, d), floor), d, p + I.off_L);
    if (I.mode == StabilityMode::Parametrised) {
      Eigen::MatrixXd C = -0.5 * (A + A.transpose());
      C.diagonal().array() -= I.epsA;
      pack_lower(chol_clamped(C, 1e-12), d, p + I.off_M);
      const Eigen::MatrixXd Sk = 0.5 * (A - A.transpose());
      pack_strict_upper(Sk, d, p + I.off_S);
      if (I.obj == Objective::Likelihood) {
        Eigen::MatrixXd R = S.bottomRightCorner(d, d) - A * S.topRightCorner(d, d);
        R.diagonal().array() -= I.eps;
        pack_chol(chol_clamped(R, floor), d, p + I.off_N);
      }
    } else {
      Eigen::Map<Eigen::MatrixXd>(p + I.off_A, d, d) = A;
    }
  }
  if (I.mode == StabilityMode::Lyapunov) {
    Eigen::MatrixXd Pm = Pin.size() ? Pin : Eigen::MatrixXd::Identity(d, d);
    if (Pm.rows() != d || Pm.cols() != d) throw Error("SEDS: Lyapunov P must be d×d");
    Pm *= d / Pm.trace();
    Pm.diagonal().array() -= I.eps;  // decode adds ε back: P0 = QQᵀ + εI = Pm, trace d, so P = Pm exactly
    pack_chol(chol_clamped(Pm, 1e-9), d, th.data() + I.off_Q);
  }
  return th;
}

double SedsProblem::flops_per_evaluation(bool gradient) const {
  const Impl& I = *impl_;
  const double K = I.K, T = I.T, nf = I.nf, d = I.d, D = I.D, tr = 20.0;  // tr: one exp or log
  double per_point = 2 * K * nf + 2 * K + K * tr;  // logits, shift and exponentials, the sum
  double per_comp = D * D * D / 3 + 2 * D * D * D + 4 * D * D;  // Cholesky of Σ, Σ⁻¹, Θ row
  if (I.obj == Objective::Likelihood) {
    per_point += tr;                        // log of the sum
    if (gradient) per_point += 2 * K * nf + K;  // moments of the responsibilities
  } else {
    per_point += 2 * K * d * d + 2 * K * d + 3 * d + K;  // A_k x, f, error
    if (gradient) per_point += 2 * K * d + 2 * K + 2 * K * nf + 2 * K * d * d;  // coefficients, β, moments, Σ h e xᵀ
  }
  if (gradient) per_comp += 6 * D * D * D + 10 * d * d * d;  // centred moments, Prec·S2·Prec, backprop
  return T * per_point + K * per_comp;
}

double SedsProblem::evaluate(const Eigen::VectorXd& theta, Eigen::VectorXd* grad) {
  if (theta.size() != impl_->n) throw Error("SEDS: parameter vector has the wrong size");
  const double J = impl_->evaluate(theta, grad);
  if (std::isfinite(J)) return J;
  // Every early exit (a covariance that is not positive definite, an overflowing cost) lands here: the
  // caller always gets +inf and a defined gradient of size n (zeros), never a stale or unsized one.
  if (grad) grad->setZero(impl_->n);
  return std::numeric_limits<double>::infinity();
}

void SedsProblem::constraints(const Eigen::VectorXd& theta, Eigen::VectorXd& c, Eigen::MatrixXd* jac) const {
  if (theta.size() != impl_->n) throw Error("SEDS: parameter vector has the wrong size");
  impl_->constraints(theta, c, jac);
}

double SedsProblem::stability_margin(const Eigen::VectorXd& theta) const {
  std::vector<Impl::Comp> cs;
  Eigen::MatrixXd Pm;
  impl_->decode(theta, cs, Pm);
  double worst = -std::numeric_limits<double>::infinity();
  for (const auto& c : cs) {
    if (!c.A.allFinite()) return std::numeric_limits<double>::infinity();
    worst = std::max(worst, lambda_max(impl_->stab_matrix(c, Pm), nullptr));
  }
  return worst;
}

DsModel SedsProblem::to_model(const Eigen::VectorXd& theta) const {
  const Impl& I = *impl_;
  std::vector<Impl::Comp> cs;
  Eigen::MatrixXd Pm;
  I.decode(theta, cs, Pm);
  DsModel m;
  m.d = I.d;
  m.priors.resize(I.K);
  m.mu.resize(I.d, I.K);
  for (int k = 0; k < I.K; ++k) {
    m.priors[k] = std::exp(cs[k].log_prior);
    m.mu.col(k) = cs[k].mu;
    m.sigma.push_back(cs[k].Sx);
    m.A.push_back(cs[k].A);
  }
  m.P = Pm;
  m.target = I.target;
  m.scale = I.scale;
  m.units = I.units;
  m.frame = I.frame;
  m.objective = I.obj;
  m.stability = I.mode;
  m.stability_margin = stability_margin(theta);
  return m;
}

Gmm SedsProblem::to_joint(const Eigen::VectorXd& theta) const {
  const Impl& I = *impl_;
  const int d = I.d;
  std::vector<Impl::Comp> cs;
  Eigen::MatrixXd Pm;
  I.decode(theta, cs, Pm);
  Gmm g;
  g.priors.resize(I.K);
  g.means.resize(2 * d, I.K);
  for (int k = 0; k < I.K; ++k) {
    const auto& c = cs[k];
    g.priors[k] = std::exp(c.log_prior);
    g.means.col(k).head(d) = c.mu;
    g.means.col(k).tail(d) = c.A * c.mu;
    if (I.obj == Objective::Likelihood) {
      g.covs.push_back(c.Sig);
    } else {
      Eigen::MatrixXd S(2 * d, 2 * d);
      S.topLeftCorner(d, d) = c.Sx;
      S.bottomLeftCorner(d, d) = c.A * c.Sx;
      S.topRightCorner(d, d) = S.bottomLeftCorner(d, d).transpose();
      S.bottomRightCorner(d, d) = c.A * c.Sx * c.A.transpose();
      S.bottomRightCorner(d, d).diagonal().array() += I.eps;
      g.covs.push_back(S);
    }
  }
  return g;
}

Eigen::VectorXd SedsProblem::project_feasible(const Eigen::VectorXd& theta) const {
  const Impl& I = *impl_;
  if (theta.size() != I.n) throw Error("SEDS: parameter vector has the wrong size");
  if (I.mode == StabilityMode::Parametrised) return theta;
  const int d = I.d;
  Gmm g = to_joint(theta);
  const DsModel m = to_model(theta);
  const Eigen::MatrixXd P = I.mode == StabilityMode::Lyapunov ? m.P : Eigen::MatrixXd::Identity(d, d);
  const Eigen::LLT<Eigen::MatrixXd> pl(P);
  const Eigen::MatrixXd L = pl.matrixL();
  const Eigen::MatrixXd Linv = L.inverse();
  const double lam_min = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P, Eigen::EigenvaluesOnly).eigenvalues()(0);
  const double c = I.margin / (2.0 * lam_min);  // sym(Ã) ≼ −c I  ⇒  AᵀP + PA = 2 L sym(Ã) Lᵀ ≼ −margin I
  for (int k = 0; k < I.K; ++k) {
    Eigen::MatrixXd& S = g.covs[k];
    const Eigen::MatrixXd Sx = S.topLeftCorner(d, d);
    const Eigen::MatrixXd Sx_inv = Sx.inverse();
    const Eigen::MatrixXd A = S.bottomLeftCorner(d, d) * Sx_inv;
    const Eigen::MatrixXd Sr = S.bottomRightCorner(d, d) - A * Sx * A.transpose();  // conditional covariance of ξ̇
    const Eigen::MatrixXd At = L.transpose() * A * Linv.transpose();
    const Eigen::MatrixXd B = 0.5 * (At + At.transpose()), W = 0.5 * (At - At.transpose());
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(B);
    const Eigen::VectorXd lam = es.eigenvalues().cwiseMin(-c);
    const Eigen::MatrixXd At2 = es.eigenvectors() * lam.asDiagonal() * es.eigenvectors().transpose() + W;
    const Eigen::MatrixXd A2 = Linv.transpose() * At2 * L.transpose();
    S.bottomLeftCorner(d, d) = A2 * Sx;
    S.topRightCorner(d, d) = S.bottomLeftCorner(d, d).transpose();
    S.bottomRightCorner(d, d) = A2 * Sx * A2.transpose() + 0.5 * (Sr + Sr.transpose());
    g.means.col(k).tail(d) = A2 * g.means.col(k).head(d);
  }
  return pack(g, P);
}

}  // namespace pbd::seds
