// pbd_bench_seds — figures of the learning core, printed as Markdown:
//  1. f(ξ) per call [ns] for d = 2, 3, 6 with K = 6: DsEvaluator against a naive dynamic-size Eigen GMR
//     evaluation (inverse and determinant per call) measured in the same run;
//  2. training time end to end (preprocessing + EM + SEDS, train_motion with K given, one thread) for 2-D motions of
//     7 demos × 1000 points (synthetic S and angle shapes; LAIR and HelloWorld from the shipped data folder when
//     present) and a 3-D motion of 9 × 1000: median and worst over repetitions, EM and SEDS apart, alone and with
//     two busy training threads beside it, wall-clock and the thread's CPU time, with the load average of the moment;
//     the previous defaults (SLSQP on every point, EM to 1e-10) measured in the
//     same run as the baseline; the flop count of one cost+gradient pass and of the whole fit, the rate reached and
//     the machine's dense-GEMM rate measured in the same run (its practical peak).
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
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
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

#include <time.h>

namespace fs = std::filesystem;
using namespace pbd::seds;
using Clock = std::chrono::steady_clock;

namespace {

struct Config {
  std::string data_dir = PBD_DEFAULT_DATA_DIR;
  int reps = 5;
  std::vector<int> ks = {6};
  std::vector<int> ks3 = {8};
  std::vector<int> seeds3 = {12};    // data seeds of the synthetic 3-D motion (one row set per seed)
  std::vector<std::string> solvers;  // extra rows besides the defaults and the previous defaults
  bool load = true;
  bool baseline = true;   // the previous-defaults rows
  bool real = true;       // the rows on the shipped real data (when the folder is there)
  std::vector<std::string> objectives = {"likelihood", "mse"};
  int max_iter = 1000;
  int batches = 30;
  int calls = 20000;
  bool training = true;
  bool eval = true;
};

[[noreturn]] void usage(const char* msg) {
  std::cerr << "pbd_bench_seds: " << msg << "\n"
            << "usage: pbd_bench_seds [--data DIR] [--reps N] [--k 6] [--k3 8] [--solvers ipopt,nlopt:slsqp,...|all]\n"
               "                      [--objectives likelihood,mse] [--max-iter N] [--batches N] [--calls N]\n"
               "                      [--no-training] [--no-eval] [--no-load] [--no-baseline] [--no-real] [--seeds3 12,13,..]\n"
               "  Rows: the defaults, the previous defaults (baseline) and one row per --solvers entry; nlopt:lbfgs and\n"
               "  nlopt:bobyqa run the parametrised (stable by construction) model, the others the SEDS constraint.\n"
               "  --no-load skips the runs beside two busy training threads; --no-baseline the previous-defaults rows;\n"
               "  --no-real the LAIR and HelloWorld motions (only the synthetic 2-D S and angle and 3-D S motions);\n"
               "  --seeds3 times the 3-D motion generated with each of these data seeds (default 12).\n";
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

volatile double g_sink = 0;  // keeps the optimiser from dropping the evaluations

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
double worst(const std::vector<double>& v) { return v.empty() ? NAN : *std::max_element(v.begin(), v.end()); }

// CPU time of the calling thread [s] (what a fit costs, whatever else the machine runs).
double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// The 1-minute load average ("—" where unavailable).
std::string load_average() {
  double l[3] = {NAN, NAN, NAN};
  if (getloadavg(l, 3) < 1) return "—";
  char b[64];
  std::snprintf(b, sizeof b, "%.2f", l[0]);
  return b;
}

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
  DemoSet demos;                  // 7 demos (first 7 of the file), 9 for the 3-D motion
  PreprocessOptions preprocess;   // every demo resampled to 1000 points uniformly in time (+ dataset defaults)
  std::vector<int> ks;            // K values to time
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
    out.push_back({d.name + " 2-D 7×1000 (mm)", d, thousand_points(), c.ks});
  }
  for (int seed : c.seeds3) {
    SyntheticOptions o;
    o.shape = SyntheticShape::SShape;
    o.dim = 3;
    o.n_demos = 9;
    o.points = 1000;
    o.units_scale = 100.0;
    o.units = "mm";
    o.noise_std = 0.2;
    o.seed = static_cast<std::uint64_t>(seed);
    DemoSet d = make_synthetic_demos(o);
    d.name = "synthetic sshape 3-D";
    out.push_back({d.name + " 9×1000 (mm)" + (c.seeds3.size() > 1 ? ", seed " + std::to_string(seed) : std::string()), d,
                   thousand_points(), c.ks3});
  }
  struct Real {
    const char* folder;
    const char* motion;
    const char* units;
    BenchDataset kind;
  };
  if (!c.real) return out;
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
    out.push_back({d.name + " 2-D 7×1000 (" + r.units + ")", d, with_dataset_defaults(bo).train.preprocess, c.ks});
  }
  return out;
}

// The machine's practical peak: a dense double GEMM (Eigen, one thread, the flags this program is built with), per
// second of the thread's CPU time (best of 7: the highest rate the core delivered).
double gemm_gflops() {
  const int n = 384;
  const Eigen::MatrixXd A = Eigen::MatrixXd::Random(n, n), B = Eigen::MatrixXd::Random(n, n);
  Eigen::MatrixXd C(n, n);
  std::vector<double> rates;
  for (int r = 0; r < 7; ++r) {
    const double t0 = thread_cpu_s();  // CPU time: a descheduled thread does not lower the figure
    C.noalias() = A * B;
    const double s = thread_cpu_s() - t0;
    g_sink = g_sink + C(0, 0);
    rates.push_back(2.0 * n * n * n / s * 1e-9);
  }
  return *std::max_element(rates.begin(), rates.end());
}

struct Row {
  std::string label;        // which configuration
  TrainConfig config;
};

// The configurations timed: the defaults, the previous defaults (the baseline of this run), the --solvers rows.
std::vector<Row> configurations(const Config& c, Objective obj) {
  std::vector<Row> rows;
  TrainConfig def;
  def.seds.objective = obj;
  def.seds.max_iterations = c.max_iter;
  def.threads = 1;
  rows.push_back({"defaults", def});
  TrainConfig old = def;  // the defaults before this pass: SLSQP with the constraint on every sample, EM to 1e-10
  old.seds.solver = Solver::NloptSlsqp;
  old.seds.stability = StabilityMode::Constraint;
  old.seds.tolerance = 1e-7;
  old.max_training_points = 0;
  old.em_tolerance = 1e-10;
  old.shaping.max_speed_factor = 0;
  old.shaping.min_rate_factor = 0;
  if (c.baseline) rows.push_back({"previous defaults (baseline)", old});
  for (const auto& sname : c.solvers) {
    TrainConfig t = def;
    t.seds.solver = solver_from_string(sname);
    t.seds.stability = (t.seds.solver == Solver::NloptLbfgs || t.seds.solver == Solver::NloptBobyqa) ? StabilityMode::Parametrised
                                                                                                        : StabilityMode::Constraint;
    rows.push_back({sname, t});
  }
  return rows;
}

struct Timing {
  std::vector<double> total, em, seds, cpu;  // wall [s] (total, EM, SEDS) and the thread's CPU time of the whole call
  TrainOutcome first;
  std::string error;
};

Timing time_fits(const Dataset& ds, TrainConfig tc, int reps) {
  Timing t;
  for (int r = 0; r < reps; ++r) {
    tc.seed = 1;  // the same fit every time: the spread is the machine's
    try {
      const double c0 = thread_cpu_s();
      TrainOutcome out = train_motion(ds.demos, tc);  // tc.threads = 1: every step runs on this thread
      t.cpu.push_back(thread_cpu_s() - c0);
      t.total.push_back(out.seconds);
      t.em.push_back(out.em_seconds);
      t.seds.push_back(out.result.seconds);
      if (r == 0) t.first = std::move(out);
    } catch (const std::exception& e) {
      t.error = e.what();
      break;
    }
  }
  return t;
}

// Runs `fn` while two other threads train the same motion in a loop (the "two threads beside it" case).
template <class F>
void beside_two_busy_threads(const Dataset& ds, const TrainConfig& tc, F&& fn) {
  std::atomic<bool> stop{false};
  std::vector<std::thread> busy;
  for (int i = 0; i < 2; ++i)
    busy.emplace_back([&] {
      while (!stop) {
        try {
          train_motion(ds.demos, tc);
        } catch (...) {
          return;
        }
      }
    });
  fn();
  stop = true;
  for (auto& b : busy) b.join();
}

void bench_training(const Config& c) {
  std::cout << "\n## Training time, end to end\n\n";
  const double peak = gemm_gflops();
  std::cout << "train_motion with K given, one thread, " << c.reps << " repetitions (median / worst) of the same fit; total = "
               "preprocessing + k-means/EM + SEDS, wall-clock; CPU = the CPU time of the thread that ran the whole call "
               "(CLOCK_THREAD_CPUTIME_ID: what the fit costs, without the time the thread waited for a core while other jobs "
               "ran); EM and SEDS also apart (wall medians). \"beside 2\": the same while two other threads train the same "
               "motion non-stop (on a 2-core machine: every core busy). load: the 1-minute load average when the row started "
               "(this program's threads included). Flops: one cost+gradient pass (SedsProblem::flops_per_evaluation: "
               "multiply-adds 2, exp/log 20) and the whole fit (SEDS evaluations × pass + EM iterations × its two passes; "
               "k-means and the solver's own work not counted); pass CPU: one cost+gradient pass at the fitted point (median of "
               "7 × 100); rate = fit flops / median CPU time. Machine peak measured in "
               "this run: dense GEMM 384³, one thread, best of 7 per CPU second: "
            << fmt(peak) << " GFLOP/s. Load average at the start: " << load_average()
            << ". Baseline in the same run: the previous defaults (NLopt SLSQP with the "
               "stability constraint on every sample, EM to 1e-10).\n"
               "Reference (SEDS v1.95 under GNU Octave 7.3 with Octave's SQP, LASA Angle/Sshape, 7×1000, K = 4–6; "
               "quoted from docs, not measured here): likelihood 5–31 s per fit, MSE 51–140 s per fit (500-iteration cap).\n\n";
  const std::vector<Dataset> sets = datasets(c);
  std::cout << "| data | objective | configuration (solver, stability) | K | total median [s] | worst [s] | CPU median [s] | "
               "CPU worst [s] | beside 2: median [s] | worst [s] | CPU median [s] | EM [s] | SEDS [s] | evaluations | "
               "pass [MFLOP] | pass CPU [µs] | fit [GFLOP] | rate [GFLOP/s] | of peak | train Vrmse | load | status |\n"
               "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& ds : sets) {
    for (const auto& obj : c.objectives) {
      const Objective o = obj == "mse" ? Objective::Mse : Objective::Likelihood;
      for (Row row : configurations(c, o)) {
        for (int k : ds.ks) {
          TrainConfig tc = row.config;
          tc.k = k;
          tc.preprocess = ds.preprocess;
          const std::string load = load_average();  // at the start of the row's measurement
          const Timing t = time_fits(ds, tc, c.reps);
          Timing beside;
          if (c.load && t.error.empty()) beside_two_busy_threads(ds, tc, [&] { beside = time_fits(ds, tc, c.reps); });
          const TrainOutcome& out = t.first;
          double pass = NAN, fit = NAN, vr = NAN, pass_us = NAN;
          std::string status = t.error.empty() ? to_string(out.result.status) : "error: " + t.error;
          if (t.error.empty()) {
            const SedsProblem p(out.training, o, out.result.model.stability, k);
            pass = p.flops_per_evaluation(true);
            {  // CPU time of one cost+gradient pass at the fitted point, median of 7 × 100 passes
              SedsProblem q(out.training, o, out.result.model.stability, k);
              const Eigen::VectorXd th = q.pack(out.result.joint, out.result.model.P);
              Eigen::VectorXd g;
              std::vector<double> us;
              for (int r = 0; r < 7; ++r) {
                const double c0 = thread_cpu_s();
                for (int i = 0; i < 100; ++i) g_sink = g_sink + q.evaluate(th, &g);
                us.push_back((thread_cpu_s() - c0) / 100 * 1e6);
              }
              pass_us = median(us);
            }
            const double N = out.training.size(), D = 2.0 * out.training.dim(), nf = 1 + D + D * (D + 1) / 2;
            const double em_iter = 4.0 * k * nf * N + 21.0 * k * N + 20.0 * N;  // E-step and M-step passes
            fit = out.result.evaluations * pass + out.em_iterations * em_iter;
            if (out.result.status != TrainStatus::Failed) vr = evaluate(out.result.model, out.prepared).mean.vrmse;
          }
          const double rate = fit / median(t.cpu) * 1e-9;  // per CPU second: the load of other jobs does not count
          std::cout << "| " << ds.label << " | " << obj << " | " << row.label << " (" << out.result.solver << ", "
                    << to_string(out.result.model.stability) << ") | " << k << " | " << fmt(median(t.total)) << " | "
                    << fmt(worst(t.total)) << " | " << fmt(median(t.cpu)) << " | " << fmt(worst(t.cpu)) << " | "
                    << fmt(median(beside.total)) << " | " << fmt(worst(beside.total)) << " | " << fmt(median(beside.cpu))
                    << " | " << fmt(median(t.em)) << " | " << fmt(median(t.seds)) << " | " << out.result.evaluations << " | "
                    << fmt(pass * 1e-6) << " | " << fmt(pass_us) << " | " << fmt(fit * 1e-9) << " | " << fmt(rate) << " | " << fmt(100 * rate / peak, 2)
                    << " % | " << fmt(vr) << " | " << load << " | " << status << " |\n"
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
    else if (a == "--k" || a == "--k3") {
      std::vector<int>& ks = a == "--k" ? c.ks : c.ks3;
      ks.clear();
      for (const auto& s : split(value())) ks.push_back(std::atoi(s.c_str()));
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
    else if (a == "--no-load") c.load = false;
    else if (a == "--no-baseline") c.baseline = false;
    else if (a == "--no-real") c.real = false;
    else if (a == "--seeds3") {
      c.seeds3.clear();
      for (const auto& v : split(value())) c.seeds3.push_back(std::atoi(v.c_str()));
      if (c.seeds3.empty()) usage("--seeds3: no seed given");
    }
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
