// GMM: k-means++, EM, BIC, GMR, SEDS initial point. See gmm.hpp.
#include "pbd/seds/gmm.hpp"

#include "pbd/seds/ds.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>

namespace pbd::seds {
namespace {

constexpr double kLog2Pi = 1.8378770664093454836;

void check_finite(const Eigen::MatrixXd& data, const char* what) {
  if (data.size() == 0) throw Error(std::string(what) + ": no data points");
  if (!data.allFinite()) {
    for (Eigen::Index j = 0; j < data.cols(); ++j)
      for (Eigen::Index i = 0; i < data.rows(); ++i)
        if (!std::isfinite(data(i, j))) {
          std::ostringstream os;
          os << what << ": non-finite value " << data(i, j) << " at point " << j << ", dimension " << i;
          throw Error(os.str());
        }
  }
}

// Factorises Σ (adding jitter if needed, never failing for finite input). Returns log det.
double robust_llt(Eigen::MatrixXd& sigma, Eigen::LLT<Eigen::MatrixXd>& llt, double base_jitter) {
  sigma = 0.5 * (sigma + sigma.transpose());
  double jitter = base_jitter > 0 ? base_jitter : 1e-12;
  for (int attempt = 0; attempt < 60; ++attempt) {
    llt.compute(sigma);
    if (llt.info() == Eigen::Success && llt.matrixLLT().diagonal().minCoeff() > 0) {
      const double ld = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
      if (std::isfinite(ld)) return ld;
    }
    sigma.diagonal().array() += jitter;
    jitter *= 10.0;
  }
  throw Error("gmm: covariance could not be made positive definite");
}

// K×N log(π_k N(x_n; μ_k, Σ_k)).
Eigen::MatrixXd log_weighted(const Gmm& g, const Eigen::MatrixXd& X) {
  const int K = g.k(), D = g.dim();
  const Eigen::Index N = X.cols();
  Eigen::MatrixXd L(K, N);
  Eigen::LLT<Eigen::MatrixXd> llt;
  for (int k = 0; k < K; ++k) {
    Eigen::MatrixXd S = g.covs[k];
    const double logdet = robust_llt(S, llt, 1e-300);
    Eigen::MatrixXd diff = X.colwise() - g.means.col(k);
    llt.matrixL().solveInPlace(diff);
    const double c = std::log(std::max(g.priors(k), 1e-300)) - 0.5 * (D * kLog2Pi + logdet);
    L.row(k) = (c - 0.5 * diff.colwise().squaredNorm().array()).matrix();
  }
  return L;
}

Eigen::VectorXd log_sum_exp_cols(const Eigen::MatrixXd& L) {
  Eigen::VectorXd out(L.cols());
  for (Eigen::Index n = 0; n < L.cols(); ++n) {
    const double m = L.col(n).maxCoeff();
    out(n) = m + std::log((L.col(n).array() - m).exp().sum());
  }
  return out;
}

double mean_variance(const Eigen::MatrixXd& X) {
  const Eigen::VectorXd mu = X.rowwise().mean();
  const double tr = (X.colwise() - mu).squaredNorm() / static_cast<double>(X.cols());
  const double v = tr / static_cast<double>(X.rows());
  return v > 0 ? v : 1.0;
}

}  // namespace

KmeansResult kmeans(const Eigen::MatrixXd& X, int K, const KmeansOptions& o) {
  check_finite(X, "kmeans");
  if (K < 1) throw Error("kmeans: K = " + std::to_string(K) + " must be >= 1");
  if (o.max_iter < 1 || o.restarts < 1) throw Error("kmeans: max_iter and restarts must be >= 1");
  const Eigen::Index N = X.cols();
  if (N < K)
    throw Error("kmeans: K = " + std::to_string(K) + " exceeds the number of points " + std::to_string(N));
  std::mt19937_64 rng(o.seed);
  KmeansResult best;
  best.inertia = std::numeric_limits<double>::infinity();
  Eigen::VectorXd d2(N);
  for (int r = 0; r < o.restarts; ++r) {
    Eigen::MatrixXd C(X.rows(), K);
    std::uniform_int_distribution<Eigen::Index> pick(0, N - 1);
    C.col(0) = X.col(pick(rng));
    d2 = (X.colwise() - C.col(0)).colwise().squaredNorm().transpose();
    for (int k = 1; k < K; ++k) {
      const double total = d2.sum();
      if (!(total > 0))
        throw Error("kmeans: K = " + std::to_string(K) + " exceeds the number of distinct points (" +
                    std::to_string(k) + ")");
      std::uniform_real_distribution<double> u(0.0, total);
      double target = u(rng), acc = 0.0;
      Eigen::Index chosen = N - 1;
      for (Eigen::Index n = 0; n < N; ++n) {
        acc += d2(n);
        if (acc >= target && d2(n) > 0) { chosen = n; break; }
      }
      if (d2(chosen) <= 0)
        for (Eigen::Index n = N - 1; n >= 0; --n)
          if (d2(n) > 0) { chosen = n; break; }
      C.col(k) = X.col(chosen);
      d2 = d2.cwiseMin((X.colwise() - C.col(k)).colwise().squaredNorm().transpose());
    }
    std::vector<int> labels(N, -1);
    int it = 0;
    double inertia = 0.0;
    for (; it < o.max_iter; ++it) {
      bool changed = false;
      inertia = 0.0;
      for (Eigen::Index n = 0; n < N; ++n) {
        Eigen::Index kbest;
        const double dist = (C.colwise() - X.col(n)).colwise().squaredNorm().minCoeff(&kbest);
        inertia += dist;
        d2(n) = dist;
        if (labels[n] != static_cast<int>(kbest)) { labels[n] = static_cast<int>(kbest); changed = true; }
      }
      if (!changed && it > 0) break;
      Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(X.rows(), K);
      Eigen::VectorXi cnt = Eigen::VectorXi::Zero(K);
      for (Eigen::Index n = 0; n < N; ++n) { sum.col(labels[n]) += X.col(n); ++cnt(labels[n]); }
      for (int k = 0; k < K; ++k) {
        if (cnt(k) > 0) {
          C.col(k) = sum.col(k) / cnt(k);
        } else {  // empty cluster: move it to the point farthest from its centre
          Eigen::Index far;
          d2.maxCoeff(&far);
          C.col(k) = X.col(far);
          d2(far) = 0.0;
        }
      }
    }
    if (inertia < best.inertia) {
      best.inertia = inertia;
      best.centers = C;
      best.labels = labels;
      best.iterations = it;
    }
  }
  return best;
}

int min_points_for(int K, int D) { return K * (D + 1); }

void validate(const Gmm& g, const std::string& what) {
  const int K = g.k(), D = g.dim();
  if (K < 1 || D < 1) throw Error(what + ": empty mixture");
  if (g.priors.size() != K || static_cast<int>(g.covs.size()) != K)
    throw Error(what + ": priors/covs count does not match K = " + std::to_string(K));
  if (!g.priors.allFinite() || g.priors.minCoeff() <= 0 || std::abs(g.priors.sum() - 1.0) > 1e-9)
    throw Error(what + ": priors must be positive and sum to 1");
  if (!g.means.allFinite()) throw Error(what + ": non-finite mean");
  for (int k = 0; k < K; ++k) {
    const Eigen::MatrixXd& S = g.covs[k];
    if (S.rows() != D || S.cols() != D) throw Error(what + ": covariance " + std::to_string(k) + " is not D×D");
    if (!S.allFinite() || (S - S.transpose()).cwiseAbs().maxCoeff() > 1e-9 * (1.0 + S.cwiseAbs().maxCoeff()))
      throw Error(what + ": covariance " + std::to_string(k) + " is not symmetric/finite");
    Eigen::LLT<Eigen::MatrixXd> llt(S);
    if (llt.info() != Eigen::Success) throw Error(what + ": covariance " + std::to_string(k) + " is not positive definite");
  }
}

Eigen::VectorXd log_pdf(const Gmm& g, const Eigen::MatrixXd& X) {
  if (X.rows() != g.dim()) throw Error("gmm log_pdf: data dimension does not match the mixture");
  return log_sum_exp_cols(log_weighted(g, X));
}

double log_likelihood(const Gmm& g, const Eigen::MatrixXd& X) { return log_pdf(g, X).sum(); }

Eigen::MatrixXd responsibilities(const Gmm& g, const Eigen::MatrixXd& X) {
  Eigen::MatrixXd L = log_weighted(g, X);
  const Eigen::VectorXd lse = log_sum_exp_cols(L);
  for (Eigen::Index n = 0; n < L.cols(); ++n) L.col(n) = (L.col(n).array() - lse(n)).exp().matrix();
  return L;
}

EmResult fit_gmm(const Eigen::MatrixXd& X, const Gmm& initial, const EmOptions& o) {
  check_finite(X, "gmm");
  validate(initial, "gmm initial");
  if (initial.dim() != X.rows()) throw Error("gmm: initial mixture dimension does not match the data");
  const int K = initial.k(), D = initial.dim();
  const Eigen::Index N = X.cols();
  const double reg = o.reg_covar * mean_variance(X);
  EmResult res;
  res.gmm = initial;
  Gmm& g = res.gmm;
  double prev = -std::numeric_limits<double>::infinity();
  for (int it = 0; it < o.max_iter; ++it) {
    Eigen::MatrixXd R = log_weighted(g, X);
    const Eigen::VectorXd lse = log_sum_exp_cols(R);
    const double ll = lse.sum();
    res.log_likelihood = ll;
    res.iterations = it;
    if (std::abs(ll - prev) < o.tol * static_cast<double>(N)) { res.converged = true; break; }
    prev = ll;
    for (Eigen::Index n = 0; n < N; ++n) R.col(n) = (R.col(n).array() - lse(n)).exp().matrix();
    const Eigen::VectorXd Nk = R.rowwise().sum();
    for (int k = 0; k < K; ++k) {
      if (!(Nk(k) > 1e-8 * static_cast<double>(N))) {
        // Dead component: re-seed it at the worst-explained point with a broad covariance.
        Eigen::Index worst;
        lse.minCoeff(&worst);
        g.means.col(k) = X.col(worst);
        g.covs[k] = Eigen::MatrixXd::Identity(D, D) * (reg / std::max(o.reg_covar, 1e-300)) * 0.1;
        g.covs[k].diagonal().array() += reg;
        g.priors(k) = 1.0 / static_cast<double>(N);
        continue;
      }
      g.priors(k) = Nk(k) / static_cast<double>(N);
      g.means.col(k) = X * R.row(k).transpose() / Nk(k);
      const Eigen::MatrixXd diff = X.colwise() - g.means.col(k);
      Eigen::MatrixXd S = (diff * R.row(k).transpose().asDiagonal()) * diff.transpose() / Nk(k);
      S.diagonal().array() += reg;
      Eigen::LLT<Eigen::MatrixXd> llt;
      robust_llt(S, llt, reg);
      g.covs[k] = S;
    }
    g.priors /= g.priors.sum();
    res.iterations = it + 1;
  }
  if (!res.converged) res.log_likelihood = log_likelihood(g, X);
  return res;
}

EmResult fit_gmm(const Eigen::MatrixXd& X, int K, const EmOptions& o) {
  check_finite(X, "gmm");
  const int D = static_cast<int>(X.rows());
  if (K < 1) throw Error("gmm: K = " + std::to_string(K) + " must be >= 1");
  if (X.cols() < min_points_for(K, D)) {
    std::ostringstream os;
    os << "gmm: K = " << K << " is more than the data support: needs at least " << min_points_for(K, D)
       << " points (K·(D+1), D = " << D << "), data have " << X.cols();
    throw Error(os.str());
  }
  const KmeansResult km = kmeans(X, K, o.kmeans);
  const double reg = o.reg_covar * mean_variance(X);
  Gmm g;
  g.priors = Eigen::VectorXd::Zero(K);
  g.means = km.centers;
  g.covs.assign(K, Eigen::MatrixXd::Zero(D, D));
  for (Eigen::Index n = 0; n < X.cols(); ++n) {
    const int k = km.labels[n];
    g.priors(k) += 1.0;
    const Eigen::VectorXd dv = X.col(n) - km.centers.col(k);
    g.covs[k] += dv * dv.transpose();
  }
  for (int k = 0; k < K; ++k) {
    if (g.priors(k) > 0) g.covs[k] /= g.priors(k);
    g.covs[k].diagonal().array() += reg;
    if (g.priors(k) < 2) g.covs[k] += Eigen::MatrixXd::Identity(D, D) * mean_variance(X) * 0.01;
    g.priors(k) = std::max(g.priors(k), 1.0);
    Eigen::LLT<Eigen::MatrixXd> llt;
    robust_llt(g.covs[k], llt, reg);
  }
  g.priors /= g.priors.sum();
  return fit_gmm(X, g, o);
}

int gmm_free_parameters(int K, int D) { return (K - 1) + K * D + K * D * (D + 1) / 2; }

double bic(double ll, int n_params, int n_points) {
  return -ll + 0.5 * n_params * std::log(static_cast<double>(n_points));
}

BicTable select_k(const Eigen::MatrixXd& X, int k_min, int k_max, const EmOptions& o) {
  if (k_min < 1 || k_max < k_min)
    throw Error("select_k: invalid range k_min = " + std::to_string(k_min) + ", k_max = " + std::to_string(k_max));
  const int D = static_cast<int>(X.rows());
  if (X.cols() < min_points_for(k_max, D)) {
    std::ostringstream os;
    os << "select_k: k_max = " << k_max << " is more than the data support: needs at least "
       << min_points_for(k_max, D) << " points, data have " << X.cols();
    throw Error(os.str());
  }
  BicTable t;
  double best = std::numeric_limits<double>::infinity();
  for (int K = k_min; K <= k_max; ++K) {
    const EmResult r = fit_gmm(X, K, o);
    BicRow row;
    row.k = K;
    row.log_likelihood = r.log_likelihood;
    row.n_params = gmm_free_parameters(K, D);
    row.bic = bic(r.log_likelihood, row.n_params, static_cast<int>(X.cols()));
    row.iterations = r.iterations;
    t.rows.push_back(row);
    if (row.bic < best) { best = row.bic; t.best_k = K; }
  }
  return t;
}

Eigen::MatrixXd gmr(const Gmm& g, const Eigen::MatrixXd& in) {
  const int D = g.dim(), di = static_cast<int>(in.rows()), dout = D - di, K = g.k();
  if (di < 1 || dout < 1) throw Error("gmr: input dimension must be between 1 and D − 1");
  Gmm marg;
  marg.priors = g.priors;
  marg.means = g.means.topRows(di);
  std::vector<Eigen::MatrixXd> gain(K);
  for (int k = 0; k < K; ++k) {
    marg.covs.push_back(g.covs[k].topLeftCorner(di, di));
    gain[k] = g.covs[k].bottomLeftCorner(dout, di) * marg.covs[k].inverse();
  }
  const Eigen::MatrixXd H = responsibilities(marg, in);
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(dout, in.cols());
  for (int k = 0; k < K; ++k) {
    const Eigen::MatrixXd ck =
        (gain[k] * (in.colwise() - marg.means.col(k))).colwise() + g.means.col(k).tail(dout);
    out += ck * H.row(k).transpose().asDiagonal();
  }
  return out;
}

Gmm seds_initial_guess(const Gmm& joint, double min_rate) {
  validate(joint, "seds_initial_guess");
  const int D = joint.dim();
  if (D % 2 != 0) throw Error("seds_initial_guess: the joint GMM must have an even dimension 2d, got " + std::to_string(D));
  const int d = D / 2;
  Gmm g = joint;
  for (int k = 0; k < joint.k(); ++k) {
    const Eigen::MatrixXd& S = joint.covs[k];
    Eigen::MatrixXd T = Eigen::MatrixXd::Zero(D, D);
    Eigen::VectorXd a(d);
    for (int i = 0; i < d; ++i) {
      const double sx = S(i, i), sv = S(d + i, d + i);
      double c = std::abs(S(d + i, i));
      c = std::max(c, min_rate * sx);
      c = std::min(c, 0.99 * std::sqrt(sx * sv));
      T(i, i) = sx;
      T(d + i, d + i) = sv;
      T(d + i, i) = T(i, d + i) = -c;
      a(i) = -c / sx;
    }
    g.covs[k] = T;
    g.means.col(k).tail(d) = a.cwiseProduct(g.means.col(k).head(d));
  }
  return g;
}

DsModel ds_from_gmm(const Gmm& joint, const TrainingSet& ts, const std::string& name) {
  validate(joint, "ds_from_gmm");
  const int D = joint.dim();
  if (D % 2 != 0) throw Error("ds_from_gmm: the joint GMM must have an even dimension 2d");
  const int d = D / 2, K = joint.k();
  DsModel m;
  m.name = name;
  m.d = d;
  m.priors = joint.priors;
  m.mu = joint.means.topRows(d);
  for (int k = 0; k < K; ++k) {
    m.sigma.push_back(joint.covs[k].topLeftCorner(d, d));
    m.A.push_back(joint.covs[k].bottomLeftCorner(d, d) * m.sigma.back().inverse());
  }
  m.P = Eigen::MatrixXd::Identity(d, d);
  m.target = ts.target.size() == d ? ts.target : Eigen::VectorXd::Zero(d);
  m.scale = ts.scale;
  m.units = ts.units;
  m.frame = ts.frame;
  m.stability_margin = stability_margin(m);
  return m;
}

}  // namespace pbd::seds
