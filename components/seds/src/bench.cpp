// pbd::seds — training one motion end to end, evaluating, and benchmark protocols (see bench.hpp).
#include "pbd/seds/bench.hpp"

#include "pbd/seds/ds.hpp"
#include "pbd/seds/gmm.hpp"
#include "pbd/seds/io.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>

namespace fs = std::filesystem;

namespace pbd::seds {
namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string num(double v, int prec = 4) {
  if (!std::isfinite(v)) return "nan";
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", prec, v);
  return b;
}

// ---------------------------------------------------------------------------------------------------------
// Preprocessing (original units): shift to the goal, smoothing, resampling, velocities.

// Forward differences, last sample 0 (the convention of the shipped datasets and of LASA).
Eigen::MatrixXd forward_velocity(const Demo& d) {
  const Eigen::Index n = d.pos.cols();
  Eigen::MatrixXd v = Eigen::MatrixXd::Zero(d.pos.rows(), n);
  for (Eigen::Index j = 0; j + 1 < n; ++j) {
    const double dt = d.t[static_cast<std::size_t>(j + 1)] - d.t[static_cast<std::size_t>(j)];
    if (dt > 0) v.col(j) = (d.pos.col(j + 1) - d.pos.col(j)) / dt;
  }
  return v;
}

// Three passes of a centred 5-point moving average; the end points are kept.
void smooth_positions(Demo& d) {
  const Eigen::Index n = d.pos.cols();
  if (n < 5) return;
  for (int pass = 0; pass < 3; ++pass) {
    Eigen::MatrixXd s = d.pos;
    for (Eigen::Index j = 1; j + 1 < n; ++j) {
      const Eigen::Index h = std::min<Eigen::Index>({2, j, n - 1 - j});
      s.col(j) = d.pos.middleCols(j - h, 2 * h + 1).rowwise().mean();
    }
    d.pos = s;
  }
}

Demo resample_demo(const Demo& d, int m) {
  const Eigen::Index n = d.pos.cols();
  Demo r;
  r.source = d.source;
  r.pos.resize(d.pos.rows(), m);
  r.t.resize(static_cast<std::size_t>(m));
  const double t0 = d.t.front(), t1 = d.t.back();
  Eigen::Index j = 0;
  for (int i = 0; i < m; ++i) {
    const double t = t0 + (t1 - t0) * i / (m - 1);
    while (j + 2 < n && d.t[static_cast<std::size_t>(j + 1)] < t) ++j;
    const double ta = d.t[static_cast<std::size_t>(j)], tb = d.t[static_cast<std::size_t>(j + 1)];
    const double w = tb > ta ? std::clamp((t - ta) / (tb - ta), 0.0, 1.0) : 0.0;
    r.pos.col(i) = (1 - w) * d.pos.col(j) + w * d.pos.col(j + 1);
    r.t[static_cast<std::size_t>(i)] = t;
  }
  return r;
}

void check_demos(const DemoSet& s) {
  if (s.demos.empty()) throw Error("no demonstrations" + (s.name.empty() ? std::string() : " in '" + s.name + "'"));
  const int d = s.dim();
  for (std::size_t i = 0; i < s.demos.size(); ++i) {
    const Demo& dm = s.demos[i];
    const std::string who = "demo " + std::to_string(i) + (dm.source.empty() ? "" : " (" + dm.source + ")");
    if (dm.pos.rows() != d) {
      throw Error(who + ": dimension " + std::to_string(dm.pos.rows()) + ", demo 0 has " + std::to_string(d));
    }
    if (dm.pos.cols() < 3) throw Error(who + ": " + std::to_string(dm.pos.cols()) + " samples (need at least 3)");
    if (static_cast<Eigen::Index>(dm.t.size()) != dm.pos.cols()) {
      throw Error(who + ": " + std::to_string(dm.t.size()) + " time stamps for " + std::to_string(dm.pos.cols()) + " samples");
    }
    for (std::size_t j = 1; j < dm.t.size(); ++j) {
      if (!(dm.t[j] > dm.t[j - 1])) {
        throw Error(who + ": time stamps not strictly increasing at sample " + std::to_string(j) + " (t = " + num(dm.t[j]) +
                    " after " + num(dm.t[j - 1]) + ")");
      }
    }
    if (!dm.pos.allFinite()) throw Error(who + ": non-finite position");
  }
}

Eigen::VectorXd mean_end(const DemoSet& s) {
  Eigen::VectorXd e = Eigen::VectorXd::Zero(s.dim());
  for (const auto& d : s.demos) e += d.pos.col(d.pos.cols() - 1);
  return e / static_cast<double>(s.demos.size());
}

// Shift / smooth / resample and fill `vel` of every demo. The target is given (already decided).
DemoSet prepare(const DemoSet& in, const TrainConfig& c, const Eigen::VectorXd& target) {
  DemoSet out = in;
  for (auto& d : out.demos) {
    bool changed = false;
    if (c.shift_to_goal) {
      const Eigen::VectorXd off = target - d.pos.col(d.pos.cols() - 1);
      d.pos.colwise() += off;
    }
    if (c.smooth) {
      smooth_positions(d);
      changed = true;
    }
    if (c.resample > 0 && c.resample != d.pos.cols()) {
      d = resample_demo(d, c.resample);
      changed = true;
    }
    if (changed || d.vel.cols() != d.pos.cols() || d.vel.rows() != d.pos.rows()) d.vel = forward_velocity(d);
  }
  return out;
}

TrainingSet to_training(const DemoSet& s, const Eigen::VectorXd& target, const std::string& record) {
  TrainingSet ts;
  const int d = s.dim();
  Eigen::Index T = 0;
  for (const auto& dm : s.demos) T += dm.pos.cols();
  ts.x.resize(d, T);
  ts.xd.resize(d, T);
  double scale = 0;
  Eigen::Index c = 0;
  for (const auto& dm : s.demos) {
    ts.x.middleCols(c, dm.pos.cols()) = dm.pos.colwise() - target;
    ts.xd.middleCols(c, dm.pos.cols()) = dm.vel;
    ts.lengths.push_back(static_cast<int>(dm.pos.cols()));
    ts.t.push_back(dm.t);
    c += dm.pos.cols();
  }
  for (Eigen::Index j = 0; j < T; ++j) scale = std::max(scale, ts.x.col(j).norm());
  if (!(scale > 0)) scale = 1.0;
  ts.x /= scale;
  ts.xd /= scale;
  ts.target = target;
  ts.scale = scale;
  ts.units = s.units;
  ts.frame = s.frame;
  ts.preprocessing = record + "; scale " + num(scale) + " " + s.units + " per normalised unit";
  return ts;
}

// ---------------------------------------------------------------------------------------------------------
// Metrics (docs/metrics.md definitions)

double tri_area(const Eigen::VectorXd& a, const Eigen::VectorXd& b, const Eigen::VectorXd& c) {
  const Eigen::VectorXd u = b - a, v = c - a;
  const double q = u.squaredNorm() * v.squaredNorm() - std::pow(u.dot(v), 2);
  return 0.5 * std::sqrt(std::max(q, 0.0));
}

double dtw_distance(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  const Eigen::Index n = a.cols(), m = b.cols();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> prev(static_cast<std::size_t>(m + 1), inf), cur(static_cast<std::size_t>(m + 1), inf);
  prev[0] = 0;
  for (Eigen::Index i = 1; i <= n; ++i) {
    cur[0] = inf;
    for (Eigen::Index j = 1; j <= m; ++j) {
      const double cost = (a.col(i - 1) - b.col(j - 1)).norm();
      cur[static_cast<std::size_t>(j)] =
          cost + std::min({prev[static_cast<std::size_t>(j)], cur[static_cast<std::size_t>(j - 1)], prev[static_cast<std::size_t>(j - 1)]});
    }
    std::swap(prev, cur);
  }
  return prev[static_cast<std::size_t>(m)];
}

double frechet_distance(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  const Eigen::Index n = a.cols(), m = b.cols();
  std::vector<double> prev(static_cast<std::size_t>(m)), cur(static_cast<std::size_t>(m));
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < m; ++j) {
      const double dd = (a.col(i) - b.col(j)).norm();
      double best;
      if (i == 0 && j == 0) best = dd;
      else if (i == 0) best = std::max(cur[static_cast<std::size_t>(j - 1)], dd);
      else if (j == 0) best = std::max(prev[0], dd);
      else best = std::max(std::min({prev[static_cast<std::size_t>(j)], prev[static_cast<std::size_t>(j - 1)], cur[static_cast<std::size_t>(j - 1)]}), dd);
      cur[static_cast<std::size_t>(j)] = best;
    }
    std::swap(prev, cur);
  }
  return prev[static_cast<std::size_t>(m - 1)];
}

struct PointSums {
  double sq = 0;   // Σ ‖f − ẋ‖²
  double dir = 0;  // Σ |1 − cos|
  long n = 0, ndir = 0;
};

MotionMetrics demo_metrics(const DsEvaluator& ev, const Demo& dm, const Eigen::MatrixXd& vel, PointSums& sums,
                           Eigen::MatrixXd& repro) {
  MotionMetrics m;
  m.demos = 1;
  const Eigen::MatrixXd f = ev.velocities(dm.pos);
  PointSums s;
  for (Eigen::Index j = 0; j < dm.pos.cols(); ++j) {
    s.sq += (f.col(j) - vel.col(j)).squaredNorm();
    ++s.n;
    const double nf = f.col(j).norm(), nv = vel.col(j).norm();
    if (nf > 0 && nv > 0) {
      s.dir += std::abs(1.0 - f.col(j).dot(vel.col(j)) / (nf * nv));
      ++s.ndir;
    }
  }
  m.vrmse = std::sqrt(s.sq / static_cast<double>(std::max<long>(s.n, 1)));
  m.direction_error = s.ndir ? s.dir / static_cast<double>(s.ndir) : 0.0;
  sums.sq += s.sq;
  sums.dir += s.dir;
  sums.n += s.n;
  sums.ndir += s.ndir;
  const Trajectory tr = reproduce_on_grid(ev, dm.pos.col(0), dm.t, Integrator::Euler);
  repro = tr.x;
  double area = 0;
  for (Eigen::Index j = 0; j + 1 < dm.pos.cols(); ++j) {
    area += tri_area(dm.pos.col(j), dm.pos.col(j + 1), repro.col(j + 1)) + tri_area(dm.pos.col(j), repro.col(j + 1), repro.col(j));
  }
  m.swept_area = area;
  m.dtw = dtw_distance(repro, dm.pos);
  m.frechet = frechet_distance(repro, dm.pos);
  m.final_error = (repro.col(repro.cols() - 1) - ev.target()).norm();
  return m;
}

MotionMetrics mean_of(const std::vector<MotionMetrics>& v, const PointSums& sums) {
  MotionMetrics m;
  m.demos = static_cast<int>(v.size());
  if (v.empty()) return m;
  for (const auto& x : v) {
    m.swept_area += x.swept_area;
    m.dtw += x.dtw;
    m.frechet += x.frechet;
    m.final_error += x.final_error;
  }
  const double n = static_cast<double>(v.size());
  m.swept_area /= n;
  m.dtw /= n;
  m.frechet /= n;
  m.final_error /= n;
  m.vrmse = std::sqrt(sums.sq / static_cast<double>(std::max<long>(sums.n, 1)));
  m.direction_error = sums.ndir ? sums.dir / static_cast<double>(sums.ndir) : 0.0;
  return m;
}

}  // namespace


// ---------------------------------------------------------------------------------------------------------
// Loading (io.hpp does the parsing)

DemoSet load_demos(const std::vector<std::string>& paths) {
  if (paths.empty()) throw Error("no demonstration files given");
  DemoSet all;
  for (const auto& p : paths) {
    if (!fs::exists(p)) throw Error(p + ": no such file or folder");
    DemoSet s = read_demos(p);
    if (all.demos.empty()) {
      const std::string name = s.name;
      const std::string units = s.units;
      append_demos(all, s);
      all.name = name;
      all.units = units;
      all.frame = s.frame;
    } else {
      append_demos(all, s);
    }
  }
  return all;
}

// ---------------------------------------------------------------------------------------------------------

TrainOutcome train_motion(const DemoSet& demos, const TrainConfig& c, const ProgressCallback& progress) {
  const auto t0 = Clock::now();
  check_demos(demos);
  const int d = demos.dim();
  if (c.k < 0) throw Error("train: k = " + std::to_string(c.k) + " (need >= 1, or 0 for BIC)");
  if (c.k == 0 && (c.k_min < 1 || c.k_max < c.k_min)) {
    throw Error("train: BIC range " + std::to_string(c.k_min) + ".." + std::to_string(c.k_max) + " is empty");
  }
  if (c.resample != 0 && c.resample < 3) throw Error("train: resample = " + std::to_string(c.resample) + " (need 0 or >= 3)");
  if (c.target.size() != 0 && c.target.size() != d) {
    throw Error("train: target has " + std::to_string(c.target.size()) + " values, the demos have dimension " + std::to_string(d));
  }
  const Eigen::VectorXd target = c.target.size() == d ? c.target : mean_end(demos);
  TrainOutcome out;
  out.prepared = prepare(demos, c, target);
  std::string record = std::to_string(demos.demos.size()) + " demos; target " +
                       (c.target.size() == d ? std::string("given") : std::string("mean end point"));
  if (c.shift_to_goal) record += "; demos shifted to end at the target";
  if (c.smooth) record += "; 3×5-point moving average";
  if (c.resample > 0) record += "; resampled to " + std::to_string(c.resample) + " points";
  record += "; velocities " + std::string(c.smooth || c.resample > 0 ? "by forward differences" : "from the data or forward differences");
  out.training = to_training(out.prepared, target, record);
  const TrainingSet& ts = out.training;

  Eigen::MatrixXd joint(2 * d, ts.size());
  joint.topRows(d) = ts.x;
  joint.bottomRows(d) = ts.xd;
  EmOptions em;
  em.kmeans.seed = c.seed;
  em.kmeans.restarts = std::max(1, c.em_restarts);
  const auto te = Clock::now();
  int K = c.k;
  if (K == 0) {
    int kmax = c.k_max;
    while (kmax > c.k_min && min_points_for(kmax, 2 * d) > ts.size()) --kmax;
    out.bic = select_k(joint, c.k_min, kmax, em);
    K = out.bic.best_k;
  }
  const EmResult gm = fit_gmm(joint, K, em);
  out.em_seconds = since(te);
  out.k = K;
  SedsOptions so = c.seds;
  so.seed = c.seed;
  out.result = train_seds(ts, gm.gmm, so, progress);
  DsModel& m = out.result.model;
  m.name = demos.name;
  // A Gaussian whose prior underflowed to 0 contributes nothing to f: drop it so the model validates.
  if (m.k() > 0) {
    std::vector<int> keep;
    for (int k = 0; k < m.k(); ++k)
      if (std::isfinite(m.priors(k)) && m.priors(k) > 1e-300) keep.push_back(k);
    if (!keep.empty() && static_cast<int>(keep.size()) < m.k()) {
      DsModel r = m;
      r.priors.resize(static_cast<Eigen::Index>(keep.size()));
      r.mu.resize(m.d, static_cast<Eigen::Index>(keep.size()));
      r.sigma.clear();
      r.A.clear();
      for (std::size_t i = 0; i < keep.size(); ++i) {
        r.priors(static_cast<Eigen::Index>(i)) = m.priors(keep[i]);
        r.mu.col(static_cast<Eigen::Index>(i)) = m.mu.col(keep[i]);
        r.sigma.push_back(m.sigma[static_cast<std::size_t>(keep[i])]);
        r.A.push_back(m.A[static_cast<std::size_t>(keep[i])]);
      }
      r.priors /= r.priors.sum();
      out.result.message += " (" + std::to_string(m.k() - static_cast<int>(keep.size())) +
                            " Gaussian(s) with prior 0 dropped from the model)";
      m = r;
    }
  }
  out.seconds = since(t0);
  return out;
}

Evaluation evaluate_model(const DsModel& model, const DemoSet& demos) {
  const DsEvaluator ev(model);
  Evaluation e;
  PointSums sums;
  for (std::size_t i = 0; i < demos.demos.size(); ++i) {
    const Demo& dm = demos.demos[i];
    if (dm.pos.rows() != model.d) {
      throw Error("evaluate: demo " + std::to_string(i) + " (" + dm.source + ") has dimension " + std::to_string(dm.pos.rows()) +
                  ", the model '" + model.name + "' " + std::to_string(model.d));
    }
    if (dm.pos.cols() < 2 || static_cast<Eigen::Index>(dm.t.size()) != dm.pos.cols()) {
      throw Error("evaluate: demo " + std::to_string(i) + " (" + dm.source + ") has " + std::to_string(dm.pos.cols()) +
                  " samples and " + std::to_string(dm.t.size()) + " time stamps");
    }
    const Eigen::MatrixXd vel = dm.vel.cols() == dm.pos.cols() && dm.vel.rows() == dm.pos.rows() ? dm.vel : forward_velocity(dm);
    Eigen::MatrixXd repro;
    e.per_demo.push_back(demo_metrics(ev, dm, vel, sums, repro));
    e.reproductions.push_back(repro);
  }
  e.overall = mean_of(e.per_demo, sums);
  return e;
}

std::string evaluation_markdown(const Evaluation& e, const DemoSet& demos, const std::string& units) {
  std::ostringstream o;
  const std::string u = units.empty() ? "unit" : units;
  o << "| demo | source | points | Vrmse [" << u << "/s] | direction error | swept area [" << u << "²] | DTW [" << u
    << "] | Fréchet [" << u << "] | final-point error [" << u << "] |\n|---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t i = 0; i < e.per_demo.size(); ++i) {
    const auto& m = e.per_demo[i];
    o << "| " << i << " | " << (i < demos.demos.size() ? demos.demos[i].source : "") << " | "
      << (i < demos.demos.size() ? demos.demos[i].pos.cols() : 0) << " | " << num(m.vrmse) << " | " << num(m.direction_error)
      << " | " << num(m.swept_area) << " | " << num(m.dtw) << " | " << num(m.frechet) << " | " << num(m.final_error) << " |\n";
  }
  const auto& m = e.overall;
  o << "| **overall** | " << m.demos << " demos | | " << num(m.vrmse) << " | " << num(m.direction_error) << " | "
    << num(m.swept_area) << " | " << num(m.dtw) << " | " << num(m.frechet) << " | " << num(m.final_error) << " |\n";
  o << "\nVrmse and direction error over all points; swept area (Euler reproduction on the demo's time grid), DTW "
       "(unnormalised), Fréchet and final-point error: mean per demo.\n";
  return o.str();
}

// ---------------------------------------------------------------------------------------------------------

BenchDataset parse_bench_dataset(const std::string& name) {
  const std::string n = lower(name);
  if (n == "lasa") return BenchDataset::Lasa;
  if (n == "csv") return BenchDataset::Csv;
  if (n == "lair") return BenchDataset::Lair;
  if (n == "helloworld" || n == "hello_world") return BenchDataset::HelloWorld;
  throw Error("unknown dataset '" + name + "' (lasa, csv, lair, helloworld)");
}

const char* to_string(BenchDataset d) {
  switch (d) {
    case BenchDataset::Lasa: return "lasa";
    case BenchDataset::Lair: return "lair";
    case BenchDataset::HelloWorld: return "helloworld";
    default: return "csv";
  }
}

BenchProtocol parse_protocol(const std::string& text) {
  const std::string t = lower(text);
  if (t == "all") return {};
  int a = 0, b = 0;
  char extra = 0;
  if (t.rfind("split:", 0) == 0 && std::sscanf(t.c_str() + 6, "%d/%d%c", &a, &b, &extra) == 2 && a >= 1 && b >= 1) {
    return {a, b};
  }
  throw Error("protocol '" + text + "': use 'all' or 'split:TRAIN/TEST' with TRAIN, TEST >= 1 (e.g. split:4/3)");
}

std::string describe(const BenchProtocol& p) {
  if (p.train == 0) return "all demos of each motion train the model, and the same demos evaluate it";
  return "the first " + std::to_string(p.train) + " demos of each motion train the model, the next " + std::to_string(p.test) +
         " evaluate it (motions with fewer demos are skipped)";
}

BenchOptions with_dataset_defaults(BenchOptions o) {
  if (o.dataset == BenchDataset::Lair) {
    o.train.shift_to_goal = true;
    o.train.smooth = true;
  }
  return o;
}

std::vector<std::string> bench_motions(const BenchOptions& o) {
  if (!fs::is_directory(o.data_dir)) throw Error("bench: data folder '" + o.data_dir + "' does not exist");
  const std::string want = o.dataset == BenchDataset::Lasa ? ".mat" : ".csv";
  std::vector<std::string> all;
  for (const auto& e : fs::directory_iterator(o.data_dir)) {
    if (e.is_regular_file() && lower(e.path().extension().string()) == want) all.push_back(e.path().stem().string());
  }
  std::sort(all.begin(), all.end());
  if (all.empty()) throw Error("bench: no " + want + " files in '" + o.data_dir + "'");
  if (o.shapes.empty()) return all;
  for (const auto& s : o.shapes) {
    if (std::find(all.begin(), all.end(), s) == all.end()) {
      throw Error("bench: motion '" + s + "' not found in '" + o.data_dir + "' (no " + s + want + ")");
    }
  }
  return o.shapes;
}

namespace {

void fill_metrics_row(BenchRow& r, const TrainOutcome& out, const DemoSet& test_raw, const TrainConfig& tc) {
  const DsModel& m = out.result.model;
  r.train = evaluate_model(m, out.prepared).overall;
  if (test_raw.demos.empty()) {
    r.test = r.train;
  } else {
    const DemoSet test = prepare(test_raw, tc, m.target);
    r.test = evaluate_model(m, test).overall;
  }
}

std::string protocol_name(const BenchProtocol& p) {
  return p.train == 0 ? "all" : "split:" + std::to_string(p.train) + "/" + std::to_string(p.test);
}

const char* objective_name(Objective o) { return o == Objective::Mse ? "mse" : "likelihood"; }
const char* stability_name(StabilityMode s) {
  return s == StabilityMode::Parametrised ? "parametrised" : s == StabilityMode::Lyapunov ? "lyapunov" : "constraint";
}

}  // namespace

BenchReport run_bench(const BenchOptions& options, const std::function<void(int, int, const BenchRow&)>& on_motion,
                      const ProgressCallback& progress) {
  BenchReport rep;
  rep.options = with_dataset_defaults(options);
  const BenchOptions& o = rep.options;
  const std::vector<std::string> motions = bench_motions(o);
  const std::string ext = o.dataset == BenchDataset::Lasa ? ".mat" : ".csv";
  const char* units = o.dataset == BenchDataset::Lasa ? "mm" : o.dataset == BenchDataset::Lair ? "px"
                      : o.dataset == BenchDataset::HelloWorld ? "cm" : nullptr;
  for (std::size_t i = 0; i < motions.size(); ++i) {
    BenchRow r;
    r.motion = motions[i];
    try {
      DemoSet all = load_demos({(fs::path(o.data_dir) / (motions[i] + ext)).string()});
      if (units) all.units = units;
      r.units = all.units;
      DemoSet train = all, test;
      test.units = all.units;
      test.name = all.name;
      const int n = static_cast<int>(all.demos.size());
      if (o.protocol.train > 0) {
        if (n < o.protocol.train + o.protocol.test) {
          r.status = "skipped: " + std::to_string(n) + " demos, protocol needs " + std::to_string(o.protocol.train + o.protocol.test);
          rep.rows.push_back(r);
          if (on_motion) on_motion(static_cast<int>(i), static_cast<int>(motions.size()), r);
          continue;
        }
        train.demos.assign(all.demos.begin(), all.demos.begin() + o.protocol.train);
        test.demos.assign(all.demos.begin() + o.protocol.train, all.demos.begin() + o.protocol.train + o.protocol.test);
      }
      r.n_train = static_cast<int>(train.demos.size());
      r.n_test = test.demos.empty() ? r.n_train : static_cast<int>(test.demos.size());
      const TrainOutcome out = train_motion(train, o.train, progress);
      r.k = out.k;
      r.seconds = out.seconds;
      r.evaluations = out.result.evaluations;
      r.stability_margin = out.result.stability_margin;
      r.status = to_string(out.result.status);
      if (out.result.status != TrainStatus::Failed && out.result.model.k() > 0) {
        fill_metrics_row(r, out, test, o.train);
        r.ok = true;
      }
    } catch (const std::exception& e) {
      r.status = std::string("error: ") + e.what();
    }
    rep.rows.push_back(r);
    if (on_motion) on_motion(static_cast<int>(i), static_cast<int>(motions.size()), r);
  }
  return rep;
}

namespace {

struct Overall {
  int n = 0;
  MotionMetrics train, test;
  double seconds = 0, evaluations = 0, margin = -std::numeric_limits<double>::infinity();
};

Overall overall_of(const BenchReport& rep) {
  Overall a;
  for (const auto& r : rep.rows) {
    if (!r.ok) continue;
    ++a.n;
    for (auto [dst, src] : {std::pair<MotionMetrics*, const MotionMetrics*>{&a.train, &r.train}, {&a.test, &r.test}}) {
      dst->demos += src->demos;
      dst->vrmse += src->vrmse;
      dst->direction_error += src->direction_error;
      dst->swept_area += src->swept_area;
      dst->dtw += src->dtw;
      dst->frechet += src->frechet;
      dst->final_error += src->final_error;
    }
    a.seconds += r.seconds;
    a.evaluations += r.evaluations;
    a.margin = std::max(a.margin, r.stability_margin);
  }
  if (a.n > 0) {
    for (MotionMetrics* m : {&a.train, &a.test}) {
      m->vrmse /= a.n;
      m->direction_error /= a.n;
      m->swept_area /= a.n;
      m->dtw /= a.n;
      m->frechet /= a.n;
      m->final_error /= a.n;
    }
    a.seconds /= a.n;
    a.evaluations /= a.n;
  }
  return a;
}

std::string header_text(const BenchReport& rep) {
  const auto& o = rep.options;
  const auto& t = o.train;
  std::ostringstream h;
  h << "Dataset: " << to_string(o.dataset) << " (folder " << o.data_dir << "). Protocol: " << protocol_name(o.protocol) << " — "
    << describe(o.protocol) << ". Training: objective " << objective_name(t.seds.objective) << ", stability "
    << stability_name(t.seds.stability) << ", solver " << to_string(t.seds.solver) << ", K "
    << (t.k > 0 ? std::to_string(t.k) : "by BIC in " + std::to_string(t.k_min) + ".." + std::to_string(t.k_max))
    << ", max " << t.seds.max_iterations << " iterations, seed " << t.seed
    << (t.shift_to_goal ? ", demos shifted to the goal" : "") << (t.smooth ? ", smoothed" : "")
    << (t.resample > 0 ? ", resampled to " + std::to_string(t.resample) + " points" : "") << ".";
  return h.str();
}

}  // namespace

std::string bench_markdown(const BenchReport& rep) {
  std::ostringstream o;
  const bool split = rep.options.protocol.train > 0;
  o << "# SEDS benchmark: " << to_string(rep.options.dataset) << ", protocol " << protocol_name(rep.options.protocol) << "\n\n"
    << header_text(rep) << "\n\n"
    << "Metrics (docs/metrics.md): Vrmse = sqrt(mean ‖f(ξ) − ξ̇‖²) over all points [unit/s]; ė = mean |1 − cos∠(f, ξ̇)|; "
       "SEA = swept error area per demo (Euler reproduction from the demo's first point on its own time grid) [unit²]; "
       "DTW (unnormalised, Euclidean) and discrete Fréchet per demo [unit]; final = ‖x̂(T) − target‖ per demo [unit]; "
       "margin = max_k λ_max(A_k + A_kᵀ) (< 0: stable). Per-demo figures are means over the motion's "
    << (split ? "test" : "") << " demos.\n\n";
  o << "| motion | unit | K | train/test demos | Vrmse" << (split ? " train | Vrmse test" : "") << " | ė" << (split ? " train | ė test" : "")
    << " | SEA | DTW | Fréchet | final | time [s] | evaluations | margin | status |\n|---|---|---|---|---|"
    << (split ? "---|---|" : "") << "---|---|---|---|---|---|---|---|\n";
  const auto line = [&](const std::string& name, const std::string& unit, const std::string& k, const std::string& demos,
                        const MotionMetrics& tr, const MotionMetrics& te, double secs, double evals, double margin,
                        const std::string& status) {
    o << "| " << name << " | " << unit << " | " << k << " | " << demos << " | " << num(tr.vrmse) << " | ";
    if (split) o << num(te.vrmse) << " | ";
    o << num(tr.direction_error, 3) << " | ";
    if (split) o << num(te.direction_error, 3) << " | ";
    o << num(te.swept_area) << " | " << num(te.dtw) << " | " << num(te.frechet) << " | " << num(te.final_error) << " | "
      << num(secs, 3) << " | " << num(evals, 5) << " | " << num(margin, 3) << " | " << status << " |\n";
  };
  for (const auto& r : rep.rows) {
    if (!r.ok) {
      o << "| " << r.motion << " | " << r.units << " | " << (r.k ? std::to_string(r.k) : "—") << " | " << r.n_train << "/"
        << r.n_test << " |" << (split ? " — | — |" : "") << " — | — | — | — | — | — | " << (r.seconds > 0 ? num(r.seconds, 3) : "—")
        << " | — | — | " << r.status << " |\n";
      continue;
    }
    line(r.motion, r.units, std::to_string(r.k), std::to_string(r.n_train) + "/" + std::to_string(r.n_test), r.train, r.test,
         r.seconds, r.evaluations, r.stability_margin, r.status);
  }
  const Overall a = overall_of(rep);
  if (a.n > 0) {
    line("**overall (mean of " + std::to_string(a.n) + ")**", "", "", "", a.train, a.test, a.seconds, a.evaluations, a.margin,
         std::to_string(a.n) + "/" + std::to_string(rep.rows.size()) + " trained");
  }
  o << "\nUnits differ between motions only if the folder mixes them; the overall row averages the per-motion figures. "
       "Margin in the overall row is the worst (largest) over motions.\n";
  return o.str();
}

std::string bench_csv(const BenchReport& rep) {
  std::ostringstream o;
  std::string head = header_text(rep);
  std::replace(head.begin(), head.end(), '\n', ' ');
  o << "# " << head << "\n";
  o << "motion,unit,k,n_train,n_test,vrmse_train,vrmse_test,direction_error_train,direction_error_test,swept_area,dtw,frechet,"
       "final_error,seconds,evaluations,stability_margin,status\n";
  const auto q = [](std::string s) {
    std::replace(s.begin(), s.end(), '"', '\'');
    return "\"" + s + "\"";
  };
  const auto row = [&](const std::string& name, const std::string& unit, int k, int ntr, int nte, const MotionMetrics& tr,
                       const MotionMetrics& te, double secs, double evals, double margin, const std::string& status, bool ok) {
    o << name << "," << unit << "," << k << "," << ntr << "," << nte << ",";
    if (ok) {
      o << num(tr.vrmse, 8) << "," << num(te.vrmse, 8) << "," << num(tr.direction_error, 8) << "," << num(te.direction_error, 8)
        << "," << num(te.swept_area, 8) << "," << num(te.dtw, 8) << "," << num(te.frechet, 8) << "," << num(te.final_error, 8)
        << "," << num(secs, 6) << "," << num(evals, 8) << "," << num(margin, 6);
    } else {
      o << ",,,,,,,,," << (secs > 0 ? num(secs, 6) : "") << ",,";
    }
    o << "," << q(status) << "\n";
  };
  for (const auto& r : rep.rows)
    row(r.motion, r.units, r.k, r.n_train, r.n_test, r.train, r.test, r.seconds, r.evaluations, r.stability_margin, r.status, r.ok);
  const Overall a = overall_of(rep);
  if (a.n > 0) row("overall", "", 0, 0, 0, a.train, a.test, a.seconds, a.evaluations, a.margin, std::to_string(a.n) + " trained", true);
  return o.str();
}

}  // namespace pbd::seds
