// pbd_bench_seds — figures of the learning core, printed as Markdown:
//  1. training time for 7 demos × 1000 points in 2-D (resampled by pbd::seds::preprocess) (synthetic; LAIR and HelloWorld from the shipped data
//     folder when present) for K = 4, 5, 6, every chosen solver and cost: median and worst over repetitions,
//     velocity RMSE, cost evaluations;
//  2. f(ξ) per call [ns] for d = 2, 3, 6 with K = 6: DsEvaluator against a naive dynamic-size Eigen GMR
//     evaluation (inverse and determinant per call) measured in the same run.
// The reference MATLAB figures (seds_method.md) are quoted, not measured.
#include "pbd/seds/bench.hpp"
#include "pbd/seds/ds.hpp"
#include "pbd/seds/gmm.hpp"
#include "pbd/seds/io.hpp"
#include "pbd/seds/metrics.hpp"
#include "pbd/seds/preprocess.hpp"
#include "pbd/seds/seds.hpp"
#include "pbd/seds/synthetic.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace fs = std::filesystem;
using namespace pbd::seds;
using Clock = std::chrono::steady_clock;

namespace {

struct Config {
  std::string data_dir = PBD_DEFAULT_DATA_DIR;
  int reps = 3;
  std::vector<int> ks = {4, 5, 6};
  std::vector<std::string> solvers = {"ipopt", "nlopt:slsqp", "nlopt:lbfgs"};
  std::vector<std::string> objectives = {"likelihood", "mse"};
  int max_iter = 1000;
  int batches = 30;
  int calls = 20000;
  bool training = true;
  bool eval = true;
};

[[noreturn]] void usage(const char* msg) {
  std::cerr << "pbd_bench_seds: " << msg << "\n"
            << "usage: pbd_bench_seds [--data DIR] [--reps N] [--k 4,5,6] [--solvers ipopt,nlopt:slsqp,nlopt:lbfgs,...|all]\n"
               "                      [--objectives likelihood,mse] [--max-iter N] [--batches N] [--calls N]\n"
               "                      [--no-training] [--no-eval]\n"
               "  nlopt:lbfgs and nlopt:bobyqa run with the parametrised (stable by construction) model, the others\n"
               "  with the SEDS stability constraint.\n";
  std::exit(2);
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
double worst(const std::vector<double>& v) { return v.empty() ? NAN : *std::max_element(v.begin(), v.end()); }

std::string fmt(double v, int prec = 3) {
  if (!std::isfinite(v)) return "—";
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", prec, v);
  return b;
}

// ----------------------------------------------------------------------------------------------------------
// 1. training time

struct Dataset {
  std::string label;              // what the table says
  DemoSet demos;                  // 7 demos (first 7 of the file)
  PreprocessOptions preprocess;   // every demo resampled to 1000 points uniformly in time (+ dataset defaults)
};

// The preprocessing every data set gets: resampled to 1000 points per demo (uniformly in time) by the core.
PreprocessOptions thousand_points() {
  PreprocessOptions p;
  p.resample = ResampleMode::Time;
  p.resample_points = 1000;
  return p;
}

std::vector<Dataset> datasets(const Config& c) {
  std::vector<Dataset> out;
  for (auto shape : {SyntheticShape::SShape, SyntheticShape::Angle}) {
    SyntheticOptions o;
    o.shape = shape;
    o.n_demos = 7;
    o.points = 1000;
    o.units_scale = 100.0;  // shape of ~100 mm, like a LASA shape
    o.units = "mm";
    o.noise_std = 0.2;
    o.seed = 11;
    DemoSet d = make_synthetic_demos(o);
    d.name = "synthetic " + to_string(shape);
    out.push_back({d.name + " (mm)", d, thousand_points()});
  }
  struct Real {
    const char* folder;
    const char* motion;
    const char* units;
    BenchDataset kind;
  };
  for (const Real r : {Real{"LAIR", "capricorn", "px", BenchDataset::Lair}, Real{"HelloWorld", "h", "cm", BenchDataset::HelloWorld}}) {
    const fs::path f = fs::path(c.data_dir) / r.folder / "csv" / (std::string(r.motion) + ".csv");
    if (!fs::exists(f)) {
      std::cout << "> " << r.folder << ": " << f.string() << " not found — skipped (give --data DIR).\n";
      continue;
    }
    DemoSet d = read_csv(f.string());
    d.units = r.units;
    d.name = std::string(r.folder) + " " + r.motion;
    if (d.demos.size() < 7) {
      std::cout << "> " << d.name << ": only " << d.demos.size() << " demos — skipped.\n";
      continue;
    }
    d.demos.resize(7);
    BenchOptions bo;  // the bench's own defaults of that dataset kind (LAIR: shift to goal, Savitzky–Golay)
    bo.dataset = r.kind;
    bo.train.preprocess = thousand_points();
    out.push_back({d.name + " (" + r.units + ")", d, with_dataset_defaults(bo).train.preprocess});
  }
  return out;
}

void bench_training(const Config& c) {
  std::cout << "\n## Training time: 7 demos × 1000 points, 2-D\n\n";
  std::cout << "Repetitions: " << c.reps << " (median / worst). Time = preprocessing + EM + SEDS; evaluations = cost "
               "evaluations of the optimiser; Vrmse over all training points, in the data's unit per second.\n";
  std::cout << "Reference (SEDS v1.95 under GNU Octave 7.3 with Octave's SQP, LASA Angle/Sshape, 7×1000, K = 4–6; "
               "quoted from docs, not measured here): likelihood 5–31 s per fit, MSE 51–140 s per fit "
               "(500-iteration cap).\n\n";
  const std::vector<Dataset> sets = datasets(c);
  std::cout << "\n| data | objective | solver | stability | K | median [s] | worst [s] | evaluations | Vrmse | "
               "stability margin | status |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& ds : sets) {
    for (const auto& obj : c.objectives) {
      for (const auto& sname : c.solvers) {
        for (int k : c.ks) {
          TrainConfig tc;
          tc.k = k;
          tc.preprocess = ds.preprocess;
          tc.seds.objective = obj == "mse" ? Objective::Mse : Objective::Likelihood;
          tc.seds.solver = solver_from_string(sname);
          tc.seds.stability = (tc.seds.solver == Solver::NloptLbfgs || tc.seds.solver == Solver::NloptBobyqa)
                                  ? StabilityMode::Parametrised
                                  : StabilityMode::Constraint;
          tc.seds.max_iterations = c.max_iter;
          std::vector<double> secs;
          double vr = NAN, margin = NAN;
          int evals = 0;
          std::string status;
          std::string error;
          for (int r = 0; r < c.reps; ++r) {
            tc.seed = static_cast<unsigned>(1 + r);
            try {
              const TrainOutcome out = train_motion(ds.demos, tc);
              secs.push_back(out.seconds);
              if (r == 0) {
                evals = out.result.evaluations;
                status = to_string(out.result.status);
                margin = out.result.stability_margin;
                if (out.result.status != TrainStatus::Failed) vr = evaluate(out.result.model, out.prepared).mean.vrmse;
              }
            } catch (const std::exception& e) {
              error = e.what();
              break;
            }
          }
          std::cout << "| " << ds.label << " | " << obj << " | " << sname << " | "
                    << (tc.seds.stability == StabilityMode::Parametrised ? "parametrised" : "constraint") << " | " << k
                    << " | " << fmt(median(secs)) << " | " << fmt(worst(secs)) << " | " << evals << " | " << fmt(vr)
                    << " | " << fmt(margin, 2) << " | " << (error.empty() ? status : "error: " + error) << " |\n"
                    << std::flush;
        }
      }
    }
  }
}

// ----------------------------------------------------------------------------------------------------------
// 2. f(ξ) per call

// A random stable model: K Gaussians spread over [-1, 1]^d, A_k = −(M Mᵀ + 0.1 I) + (S − Sᵀ).
DsModel random_model(int d, int K, std::mt19937_64& rng) {
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  DsModel m;
  m.name = "random";
  m.d = d;
  m.priors = Eigen::VectorXd::Constant(K, 1.0 / K);
  m.mu.resize(d, K);
  for (int k = 0; k < K; ++k) {
    for (int i = 0; i < d; ++i) m.mu(i, k) = u(rng);
    Eigen::MatrixXd B(d, d), M(d, d), S(d, d);
    for (int i = 0; i < d; ++i)
      for (int j = 0; j < d; ++j) {
        B(i, j) = 0.3 * n01(rng);
        M(i, j) = 0.5 * n01(rng);
        S(i, j) = 0.5 * n01(rng);
      }
    m.sigma.push_back(B * B.transpose() + 0.05 * Eigen::MatrixXd::Identity(d, d));
    m.A.push_back(-(M * M.transpose() + 0.1 * Eigen::MatrixXd::Identity(d, d)) + (S - S.transpose()));
  }
  m.P = Eigen::MatrixXd::Identity(d, d);
  m.target = Eigen::VectorXd::Zero(d);
  m.scale = 1.0;
  return m;
}

// The baseline: straightforward GMR on dynamic-size Eigen objects, inverse and determinant computed per call.
Eigen::VectorXd naive_f(const DsModel& m, const Eigen::VectorXd& x) {
  const Eigen::VectorXd xt = (x - m.target) / m.scale;
  const int K = m.k();
  Eigen::VectorXd w(K);
  for (int k = 0; k < K; ++k) {
    const Eigen::MatrixXd& S = m.sigma[static_cast<std::size_t>(k)];
    const Eigen::VectorXd dx = xt - m.mu.col(k);
    const double q = dx.dot(S.inverse() * dx);
    w(k) = m.priors(k) * std::exp(-0.5 * q) / std::sqrt(std::pow(2 * M_PI, m.d) * S.determinant());
  }
  const double sw = w.sum();
  Eigen::VectorXd f = Eigen::VectorXd::Zero(m.d);
  for (int k = 0; k < K; ++k) f += (w(k) / sw) * (m.A[static_cast<std::size_t>(k)] * xt);
  return m.scale * f;
}

volatile double g_sink = 0;  // keeps the optimiser from dropping the evaluations

template <class F>
std::vector<double> time_batches(const Config& c, const Eigen::MatrixXd& pts, F&& f) {
  std::vector<double> ns;
  for (int b = 0; b < c.batches; ++b) {
    double acc = 0;
    const auto t0 = Clock::now();
    for (int i = 0; i < c.calls; ++i) acc += f(pts.col(i % pts.cols()));
    const auto t1 = Clock::now();
    g_sink = g_sink + acc;
    ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / c.calls);
  }
  return ns;
}

void bench_eval(const Config& c) {
  std::cout << "\n## f(ξ) per call, K = 6\n\n";
  std::cout << c.batches << " batches × " << c.calls
            << " calls at random points; ns per call, median / worst over batches. Baseline: dynamic-size Eigen "
               "GMR with Σ⁻¹ and det Σ computed per call, measured in the same run.\n\n";
  std::cout << "| d | DsEvaluator::velocity median | worst | naive GMR median | worst | speed-up (median) | max |f − f_naive| |\n"
               "|---|---|---|---|---|---|---|\n";
  std::mt19937_64 rng(42);
  for (int d : {2, 3, 6}) {
    const DsModel m = random_model(d, 6, rng);
    const DsEvaluator ev(m);
    std::uniform_real_distribution<double> u(-1.5, 1.5);
    Eigen::MatrixXd pts(d, 1024);
    for (int j = 0; j < pts.cols(); ++j)
      for (int i = 0; i < d; ++i) pts(i, j) = u(rng);
    double maxdiff = 0;
    for (int j = 0; j < pts.cols(); ++j) maxdiff = std::max(maxdiff, (ev(pts.col(j)) - naive_f(m, pts.col(j))).cwiseAbs().maxCoeff());
    Eigen::VectorXd out(d);
    const auto fast = time_batches(c, pts, [&](const auto& x) {
      ev.velocity(x.data(), out.data());
      return out(0);
    });
    Eigen::VectorXd xin(d);
    const auto slow = time_batches(c, pts, [&](const auto& x) {
      xin = x;
      return naive_f(m, xin)(0);
    });
    std::cout << "| " << d << " | " << fmt(median(fast)) << " | " << fmt(worst(fast)) << " | " << fmt(median(slow)) << " | "
              << fmt(worst(slow)) << " | " << fmt(median(slow) / median(fast)) << "× | " << fmt(maxdiff, 2) << " |\n"
              << std::flush;
  }
}

}  // namespace

int main(int argc, char** argv) {
  Config c;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(("option " + a + " needs a value").c_str());
      return argv[++i];
    };
    const auto integer = [&](int lo) {
      const std::string v = value();
      char* end = nullptr;
      const long n = std::strtol(v.c_str(), &end, 10);
      if (v.empty() || *end || n < lo) usage((a + ": bad value '" + v + "'").c_str());
      return static_cast<int>(n);
    };
    if (a == "--data") c.data_dir = value();
    else if (a == "--reps") c.reps = integer(1);
    else if (a == "--k") {
      c.ks.clear();
      for (const auto& s : split(value())) c.ks.push_back(std::atoi(s.c_str()));
    } else if (a == "--solvers") {
      const std::string v = value();
      c.solvers = v == "all" ? std::vector<std::string>{"ipopt", "nlopt:slsqp", "nlopt:mma", "nlopt:ccsaq", "nlopt:auglag-lbfgs",
                                                        "nlopt:cobyla", "nlopt:lbfgs", "nlopt:bobyqa"}
                             : split(v);
    } else if (a == "--objectives") c.objectives = split(value());
    else if (a == "--max-iter") c.max_iter = integer(1);
    else if (a == "--batches") c.batches = integer(1);
    else if (a == "--calls") c.calls = integer(1);
    else if (a == "--no-training") c.training = false;
    else if (a == "--no-eval") c.eval = false;
    else if (a == "--help" || a == "-h") usage("help");
    else usage(("unknown argument '" + a + "'").c_str());
  }
  for (const auto& s : c.solvers) {
    try {
      solver_from_string(s);
    } catch (const std::exception& e) {
      usage(e.what());
    }
  }
  for (const auto& o : c.objectives)
    if (o != "likelihood" && o != "mse") usage(("unknown objective '" + o + "'").c_str());
  std::cout << "# pbd_bench_seds\n\nHardware threads: " << std::thread::hardware_concurrency() << " (other jobs may share them)\n";
  if (c.eval) bench_eval(c);
  if (c.training) bench_training(c);
  return 0;
}
