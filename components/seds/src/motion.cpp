// pbd::seds — training one motion: preprocessing, the choice of K (and stability mode) by cross-validation over
// demos or BIC, candidates fitted in parallel, EM, SEDS and the shaping of the executed field (see bench.hpp).
#include "pbd/seds/bench.hpp"

#include "pbd/seds/ds.hpp"
#include "pbd/seds/gmm.hpp"
#include "pbd/seds/metrics.hpp"
#include "pbd/seds/model_io.hpp"
#include "pbd/seds/preprocess.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <functional>
#include <iomanip>
#include <limits>
#include <mutex>
#include <sstream>
#include <thread>

namespace pbd::seds {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Runs tasks 0..n−1 on `threads` threads (the calling one included); the first exception (lowest task index) is
// rethrown after all have finished. Which thread runs which task does not change any result.
void parallel_for(int n, int threads, const std::function<void(int)>& task) {
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(n));
  std::atomic<int> next{0};
  const auto worker = [&] {
    for (int i = next++; i < n; i = next++) {
      try {
        task(i);
      } catch (...) {
        errors[static_cast<std::size_t>(i)] = std::current_exception();
      }
    }
  };
  const int extra = std::max(0, std::min(threads, n) - 1);
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(extra));
  for (int t = 0; t < extra; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

// Every n-th sample of each demo so that the fit sees at most max_points samples (0 = all); at least `user`.
int subsample_for(const DemoSet& prepared, int user, int max_points) {
  long total = 0;
  for (const Demo& d : prepared.demos) total += d.pos.cols();
  if (max_points <= 0 || total <= max_points) return user;
  return std::max(user, static_cast<int>((total + max_points - 1) / max_points));
}

// One fit: EM with K components on the training set, then SEDS in the given mode, then the shaping.
struct Fit {
  SedsResult result;
  double em_seconds = 0.0;
  int em_iterations = 0;
  ArrivalCalibration arrival;
};

Fit fit_one(const TrainingSet& ts, const DemoSet& prepared, int K, StabilityMode mode, const TrainConfig& c,
            const ProgressCallback& progress, const std::string& name) {
  const int d = ts.dim();
  Eigen::MatrixXd joint(2 * d, ts.size());
  joint.topRows(d) = ts.x;
  joint.bottomRows(d) = ts.xd;
  EmOptions em;
  em.kmeans.seed = c.seed;
  em.kmeans.restarts = std::max(1, c.em_restarts);
  em.tol = c.em_tolerance;
  Fit f;
  const auto te = Clock::now();
  const EmResult gm = fit_gmm(joint, K, em);
  f.em_seconds = since(te);
  f.em_iterations = gm.iterations;
  SedsOptions so = c.seds;
  so.seed = c.seed;
  so.stability = mode;
  f.result = train_seds(ts, gm.gmm, so, progress);
  SedsResult& r = f.result;
  r.model.name = name;
  if (r.model.k() > 0) r.model.shaping = default_shaping(prepared, r.model.target, r.model.P, c.shaping);
  if (r.status != TrainStatus::Failed) {
    // train_seds promises a valid, stable model whenever status != Failed; hold it to that instead of
    // repairing the model here (a repaired model would disagree with result.joint and the solver's figures).
    try {
      validate(r.model);
    } catch (const Error& e) {
      r.message = std::string("train_seds returned an invalid model (") + e.what() + "); " + r.message;
      r.status = TrainStatus::Failed;
    }
    if (r.status != TrainStatus::Failed) f.arrival = calibrate_arrival(r.model, prepared, c.shaping);
  }
  return f;
}

// The error of a model on demos it was not fitted to (prepared like its training demos, original units).
struct HeldOut {
  double sq = 0.0;    // Σ ‖ẋ_model − ẋ_demo‖² over all points
  long points = 0;
  double sea = 0.0;   // Σ swept error area over demos
  int demos = 0, reached = 0;
};

// Velocity errors only (no reproductions).
HeldOut score_velocities(const DsModel& m, const DemoSet& demos) {
  HeldOut h;
  const DsEvaluator ds(m);
  for (const Demo& d : demos.demos) {
    h.sq += (ds.velocities(d.pos) - d.vel).squaredNorm();
    h.points += d.pos.cols();
  }
  return h;
}

HeldOut score(const DsModel& m, const DemoSet& heldout) {
  HeldOut h;
  const DsEvaluator ds(m);
  const double mm = one_millimetre_in(heldout.units);
  for (const Demo& d : heldout.demos) {
    const Eigen::MatrixXd pred = ds.velocities(d.pos);
    h.sq += (pred - d.vel).squaredNorm();
    h.points += d.pos.cols();
    const Trajectory tr = reproduce_on_grid(ds, d.pos.col(0), d.t, Integrator::Euler);
    h.sea += swept_error_area(d.pos, tr.x);
    ++h.demos;
    const double duration = d.t.back() - d.t.front();
    ReproduceOptions ro;
    ro.dt = duration / static_cast<double>(d.pos.cols() - 1);
    ro.max_time = 2.0 * duration;
    ro.tolerance = std::max(mm, 0.01 * path_length(d.pos));
    if (ro.tolerance > 0 && ro.dt > 0) h.reached += reproduce(ds, d.pos.col(0), ro).converged ? 1 : 0;
  }
  return h;
}

// Linear interpolation between order statistics; 0 for an empty set.
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(pos);
  return i + 1 < v.size() ? v[i] + (pos - static_cast<double>(i)) * (v[i + 1] - v[i]) : v[i];
}

// T_ref: the lower quartile of the demos' durations (demos of one motion differ; a short demo must arrive in 2 of its
// own durations too, and the quartile ignores a fragment).
double reference_duration(const DemoSet& prepared) {
  std::vector<double> durations;
  for (const Demo& d : prepared.demos)
    if (d.pos.cols() >= 2) durations.push_back(d.t.back() - d.t.front());
  return quantile(durations, 0.25);
}

// The arrival check of metrics::evaluate (reach): RK4 at the demo's mean step from its start, within
// max(1 mm, 1 % of its path length) of the target within horizon × its duration. The same steps and arithmetic as
// reproduce() with ReproduceOptions{dt, max_time, tolerance} (so the same verdict), without recording the path and
// with four field evaluations per step instead of five.
bool arrives(const DsEvaluator& ds, const Demo& d, double mm, double horizon) {
  const double duration = d.t.back() - d.t.front();
  const double h = duration / static_cast<double>(d.pos.cols() - 1);
  const double tolerance = std::max(mm, 0.01 * path_length(d.pos));
  const long steps = static_cast<long>(std::ceil(horizon * duration / h - 1e-9));
  const int n = ds.dim();
  const Eigen::VectorXd& target = ds.target();
  double x[kMaxDim], k1[kMaxDim], k2[kMaxDim], k3[kMaxDim], k4[kMaxDim], tmp[kMaxDim];
  for (int i = 0; i < n; ++i) x[i] = d.pos(i, 0);
  for (long j = 0;; ++j) {
    double dist2 = 0.0;
    bool finite = true;
    for (int i = 0; i < n; ++i) {
      const double e = x[i] - target(i);
      dist2 += e * e;
      finite = finite && std::isfinite(x[i]);
    }
    if (std::sqrt(dist2) <= tolerance) return true;
    if (j >= steps || !finite) return false;
    ds.velocity(x, k1);
    for (int i = 0; i < n; ++i) tmp[i] = x[i] + 0.5 * h * k1[i];
    ds.velocity(tmp, k2);
    for (int i = 0; i < n; ++i) tmp[i] = x[i] + 0.5 * h * k2[i];
    ds.velocity(tmp, k3);
    for (int i = 0; i < n; ++i) tmp[i] = x[i] + h * k3[i];
    ds.velocity(tmp, k4);
    for (int i = 0; i < n; ++i) x[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
  }
}

}  // namespace

std::string ArrivalCalibration::note() const {
  if (demos == 0) return "";
  std::ostringstream os;
  if (!raised) {
    os << reached << "/" << demos << " training demos arrive in time";
    if (reached < demos) os << " (no speed floor or approach rate up to the limits made every one arrive)";
    return os.str();
  }
  os << std::setprecision(3) << "speed floor " << floor_factor << "/T_ref, approach term " << approach_factor << "/T_ref: "
     << reached << "/" << demos << " training demos arrive in time (" << reached_before << "/" << demos
     << " with the configured shaping)";
  return os.str();
}

ArrivalCalibration calibrate_arrival(DsModel& m, const DemoSet& prepared, const ShapingConfig& c) {
  if (!(c.arrival_horizon >= 0) || !std::isfinite(c.arrival_horizon))
    throw Error("train: shaping option arrival_horizon = " + std::to_string(c.arrival_horizon) + " is invalid (>= 0)");
  if (c.arrival_horizon > 0 && (!(c.approach_min_factor > 0) || !(c.max_approach_factor >= c.approach_min_factor) ||
                                !std::isfinite(c.max_approach_factor)))
    throw Error("train: shaping options approach_min_factor = " + std::to_string(c.approach_min_factor) +
                ", max_approach_factor = " + std::to_string(c.max_approach_factor) +
                " are invalid (need 0 < approach_min_factor <= max_approach_factor)");
  if (c.arrival_horizon > 0 && !(c.fragment_fraction >= 0 && c.fragment_fraction < 1))
    throw Error("train: shaping option fragment_fraction = " + std::to_string(c.fragment_fraction) +
                " is invalid (in [0, 1))");
  if (c.arrival_horizon > 0 && (!(c.max_floor_multiple >= 1) || !std::isfinite(c.max_floor_multiple)))
    throw Error("train: shaping option max_floor_multiple = " + std::to_string(c.max_floor_multiple) +
                " is invalid (>= 1)");
  ArrivalCalibration a;
  const double T = reference_duration(prepared);
  a.approach_factor = T > 0 ? m.shaping.approach_rate * T : 0.0;
  a.floor_factor = T > 0 ? m.shaping.min_rate * T : 0.0;
  if (c.arrival_horizon == 0 || m.k() == 0 || !(T > 0)) return a;
  std::vector<const Demo*> demos;
  std::vector<double> lengths;
  for (const Demo& d : prepared.demos)
    if (d.pos.cols() >= 2 && d.t.back() > d.t.front() && path_length(d.pos) > 0) {
      demos.push_back(&d);
      lengths.push_back(path_length(d.pos));
    }
  if (demos.empty()) return a;
  // A fragment (path shorter than fragment_fraction × the median path) is held to arrival_horizon × T_ref instead of
  // its own duration: a 1.4 s piece of a 12–18 s motion (LAIR two_roads) would otherwise set the rate for the motion.
  std::vector<double> horizons;
  const double median_length = quantile(lengths, 0.5);
  for (std::size_t i = 0; i < demos.size(); ++i) {
    const double duration = demos[i]->t.back() - demos[i]->t.front();
    const bool fragment = lengths[i] < c.fragment_fraction * median_length;
    horizons.push_back(c.arrival_horizon * (fragment ? std::max(duration, T) / duration : 1.0));
  }
  DsEvaluator ds(m);
  const double mm = one_millimetre_in(prepared.units);
  const VelocityShaping given = m.shaping;
  const auto shaping = [&](double floor, double approach) {
    VelocityShaping s = given;
    s.min_rate = floor / T;
    s.approach_rate = approach / T;
    return s;
  };
  const auto count = [&](const VelocityShaping& s) {
    ds.set_shaping(s);
    int n = 0;
    for (std::size_t i = 0; i < demos.size(); ++i) n += arrives(ds, *demos[i], mm, horizons[i]) ? 1 : 0;
    return n;
  };
  const auto vrmse = [&](const VelocityShaping& s) {  // of the executed field on the training demos
    ds.set_shaping(s);
    double sq = 0.0;
    long pts = 0;
    for (const Demo* d : demos) {
      if (d->vel.cols() != d->pos.cols()) continue;
      sq += (ds.velocities(d->pos) - d->vel).squaredNorm();
      pts += d->pos.cols();
    }
    return pts > 0 ? std::sqrt(sq / static_cast<double>(pts)) : 0.0;
  };
  const int n = static_cast<int>(demos.size());
  a.demos = n;
  a.reached_before = a.reached = count(given);
  if (a.reached == n) return a;
  // For each speed floor on its ladder (the given one, ×2, ×4, .. up to max_floor_multiple; the floor can only be raised
  // where there is one), the smallest approach rate that makes every training demo arrive: up the approach ladder,
  // then bisection between the last rung that failed and the first that did not. Of these, the shaping whose executed
  // field is closest to the training demos' velocities; if none makes every demo arrive, the one that makes the most.
  struct Option {
    double floor = 0, approach = 0, vrmse = 0;
    int reached = -1;
  };
  Option best;
  const auto better = [](const Option& x, const Option& y) {
    return x.reached != y.reached ? x.reached > y.reached : x.vrmse < y.vrmse;
  };
  std::vector<double> floors{a.floor_factor};
  if (a.floor_factor > 0)
    for (double f = 2.0 * a.floor_factor; f <= c.max_floor_multiple * a.floor_factor * (1.0 + 1e-9); f *= 2.0)
      floors.push_back(f);
  for (double floor : floors) {
    Option o;
    o.floor = floor;
    double lo = a.approach_factor, hi = -1.0;
    int r = floor == a.floor_factor ? a.reached : count(shaping(floor, lo));
    if (r == n) hi = lo;
    o.approach = lo;
    o.reached = r;
    for (double f = std::max(c.approach_min_factor, a.approach_factor * std::sqrt(2.0));
         hi < 0 && f <= c.max_approach_factor * (1.0 + 1e-9); f *= std::sqrt(2.0)) {
      r = count(shaping(floor, f));
      if (r > o.reached) {
        o.reached = r;
        o.approach = f;
      }
      if (r == n) hi = f;
      else lo = f;
    }
    if (hi > lo) {
      for (int i = 0; i < 3; ++i) {
        const double mid = 0.5 * (lo + hi);
        (count(shaping(floor, mid)) == n ? hi : lo) = mid;
      }
      o.approach = hi;
    }
    o.vrmse = vrmse(shaping(o.floor, o.approach));
    if (best.reached < 0 || better(o, best)) best = o;
  }
  if (best.reached > a.reached_before) {
    m.shaping = shaping(best.floor, best.approach);
    a.floor_factor = best.floor;
    a.approach_factor = best.approach;
    a.raised = true;
    a.reached = best.reached;
  }
  return a;
}

const char* to_string(Selection s) { return s == Selection::Bic ? "bic" : "cross-validation"; }

Selection parse_selection(const std::string& name) {
  if (name == "cv" || name == "cross-validation" || name == "crossvalidation") return Selection::CrossValidation;
  if (name == "bic") return Selection::Bic;
  throw Error("unknown K selection '" + name + "' (cv, bic)");
}

VelocityShaping default_shaping(const DemoSet& prepared, const Eigen::VectorXd& target, const Eigen::MatrixXd& P,
                                const ShapingConfig& c) {
  const auto bad = [](const char* field, double v, const char* limit) {
    std::ostringstream os;
    os << "train: shaping option " << field << " = " << v << " is invalid (" << limit << ")";
    throw Error(os.str());
  };
  if (!(c.max_speed_factor >= 0) || !std::isfinite(c.max_speed_factor)) bad("max_speed_factor", c.max_speed_factor, ">= 0");
  if (c.max_speed_factor > 0 && !(c.onset_factor > 0 && c.onset_factor < c.max_speed_factor))
    bad("onset_factor", c.onset_factor, "> 0 and < max_speed_factor");
  if (!(c.min_rate_factor >= 0) || !std::isfinite(c.min_rate_factor)) bad("min_rate_factor", c.min_rate_factor, ">= 0");
  if (c.min_rate_factor > 0 && !(c.rate_radius_factor > 0 && std::isfinite(c.rate_radius_factor)))
    bad("rate_radius_factor", c.rate_radius_factor, "> 0 when min_rate_factor > 0");
  if (!(c.approach_rate_factor >= 0) || !std::isfinite(c.approach_rate_factor))
    bad("approach_rate_factor", c.approach_rate_factor, ">= 0");
  const auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  };
  double v_ref = 0.0;
  std::vector<double> durations, starts;
  for (const Demo& d : prepared.demos) {
    const Eigen::Index N = d.pos.cols();
    if (N < 2) continue;
    std::vector<double> sp(static_cast<std::size_t>(N));
    for (Eigen::Index j = 0; j < N; ++j) sp[static_cast<std::size_t>(j)] = d.vel.cols() == N ? d.vel.col(j).norm() : 0.0;
    std::sort(sp.begin(), sp.end());
    v_ref = std::max(v_ref, sp[static_cast<std::size_t>(std::floor(0.99 * static_cast<double>(N - 1)))]);
    durations.push_back(d.t.back() - d.t.front());
    const Eigen::VectorXd e = d.pos.col(0) - target;
    starts.push_back(std::sqrt(P.size() ? e.dot(P * e) : e.squaredNorm()));
  }
  VelocityShaping s;
  if (c.max_speed_factor > 0 && v_ref > 0) {
    s.max_speed = c.max_speed_factor * v_ref;
    s.speed_onset = c.onset_factor * v_ref;
  }
  // T_ref (reference_duration: the lower quartile of the durations), r_ref: the median start distance.
  const double T = quantile(durations, 0.25), r = median(starts);
  if (c.min_rate_factor > 0 && T > 0 && r > 0) {
    s.min_rate = c.min_rate_factor / T;
    s.rate_radius = c.rate_radius_factor * r;
  }
  if (c.approach_rate_factor > 0 && T > 0) s.approach_rate = c.approach_rate_factor / T;
  return s;
}

TrainOutcome train_motion(const DemoSet& demos, const TrainConfig& c, const ProgressCallback& progress) {
  const auto t0 = Clock::now();
  if (c.k < 0) throw Error("train: k = " + std::to_string(c.k) + " (need >= 1, or 0 to choose it)");
  if (c.k == 0 && (c.k_min < 1 || c.k_max < c.k_min))
    throw Error("train: K range " + std::to_string(c.k_min) + ".." + std::to_string(c.k_max) + " is empty");
  if (c.max_folds < 2) throw Error("train: max_folds = " + std::to_string(c.max_folds) + " (need >= 2)");
  if (!(c.selection_tolerance >= 0)) throw Error("train: selection_tolerance must be >= 0");
  if (c.max_training_points < 0) throw Error("train: max_training_points must be >= 0 (0 = all)");
  default_shaping(DemoSet{}, Eigen::VectorXd(), Eigen::MatrixXd(), c.shaping);  // checks the factors before any work
  {
    DsModel none;
    calibrate_arrival(none, DemoSet{}, c.shaping);  // the same for the arrival calibration's
  }
  TrainOutcome out;
  // The demos as the model will be compared with them, and the target every fit (folds too) uses.
  Eigen::VectorXd target;
  out.prepared = prepare_demos(demos, c.preprocess, &target);  // validates the demos and the options
  out.prepared.name = demos.name;
  PreprocessOptions pp = c.preprocess;
  pp.target = target;
  pp.subsample = subsample_for(out.prepared, c.preprocess.subsample, c.max_training_points);
  {
    PreprocessOptions full = c.preprocess;  // the same target (found the same way), recorded as the user asked
    full.subsample = pp.subsample;
    out.training = preprocess(demos, full);
  }
  const TrainingSet& ts = out.training;
  const int d = ts.dim();
  const int threads = c.threads > 0 ? c.threads : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));

  // Progress from several threads, one call at a time; a "stop" from the callback stops every fit.
  std::mutex progress_mutex;
  std::atomic<bool> cancelled{false};
  const ProgressCallback shared_progress = [&](const SedsProgress& p) {
    if (cancelled) return false;
    if (!progress) return true;
    std::lock_guard<std::mutex> lock(progress_mutex);
    if (!progress(p)) cancelled = true;
    return !cancelled.load();
  };

  std::vector<StabilityMode> modes = c.stability_candidates;
  if (modes.empty()) modes.push_back(c.seds.stability);
  if (c.k > 0) {  // nothing to choose
    const Fit f = fit_one(ts, out.prepared, c.k, modes.front(), c, progress, demos.name);
    out.result = f.result;
    out.k = c.k;
    out.em_seconds = f.em_seconds;
    out.em_iterations = f.em_iterations;
    out.arrival = f.arrival;
    out.seconds = since(t0);
    return out;
  }

  int kmax = c.k_max;
  while (kmax > c.k_min && min_points_for(kmax, 2 * d) > ts.size()) --kmax;
  ModelSelection& sel = out.selection;
  sel.method = c.selection;
  sel.criterion = c.criterion;
  const int n_demos = static_cast<int>(demos.demos.size());
  if (sel.method == Selection::CrossValidation && n_demos < 2) {
    sel.method = Selection::Bic;
    sel.note = "1 demo: no demo to hold out, so BIC (of the EM mixture) instead of cross-validation";
  }
  if (sel.method == Selection::Bic && modes.size() > 1) {
    sel.note += std::string(sel.note.empty() ? "" : "; ") + "BIC does not compare stability modes: " +
                to_string(modes.front()) + " used";
    modes.resize(1);
  }
  for (StabilityMode m : modes)
    for (int k = c.k_min; k <= kmax; ++k) {
      Candidate cand;
      cand.k = k;
      cand.stability = m;
      sel.candidates.push_back(cand);
    }
  const int nc = static_cast<int>(sel.candidates.size());
  std::vector<Fit> full(static_cast<std::size_t>(nc));
  std::vector<double> cand_seconds(static_cast<std::size_t>(nc), 0.0);
  const auto ts0 = Clock::now();

  if (sel.method == Selection::Bic) {
    // EM for every K (kept: the chosen one is not refitted), BIC of each, then SEDS on the chosen mixture.
    Eigen::MatrixXd joint(2 * d, ts.size());
    joint.topRows(d) = ts.x;
    joint.bottomRows(d) = ts.xd;
    EmOptions em;
    em.kmeans.seed = c.seed;
    em.kmeans.restarts = std::max(1, c.em_restarts);
    em.tol = c.em_tolerance;
    std::vector<EmResult> gm(static_cast<std::size_t>(nc));
    parallel_for(nc, threads, [&](int i) {
      const auto t = Clock::now();
      gm[static_cast<std::size_t>(i)] = fit_gmm(joint, sel.candidates[static_cast<std::size_t>(i)].k, em);
      cand_seconds[static_cast<std::size_t>(i)] = since(t);
    });
    int best = 0;
    for (int i = 0; i < nc; ++i) {
      Candidate& cd = sel.candidates[static_cast<std::size_t>(i)];
      cd.criterion = bic(gm[static_cast<std::size_t>(i)].log_likelihood, gmm_free_parameters(cd.k, 2 * d), ts.size());
      cd.seconds = cand_seconds[static_cast<std::size_t>(i)];
      cd.ok = true;
      cd.status = "EM only";
      if (cd.criterion < sel.candidates[static_cast<std::size_t>(best)].criterion) best = i;
    }
    sel.chosen = best;
    Candidate& ch = sel.candidates[static_cast<std::size_t>(best)];
    SedsOptions so = c.seds;
    so.seed = c.seed;
    so.stability = ch.stability;
    out.result = train_seds(ts, gm[static_cast<std::size_t>(best)].gmm, so, shared_progress);
    out.result.model.name = demos.name;
    if (out.result.model.k() > 0)
      out.result.model.shaping = default_shaping(out.prepared, out.result.model.target, out.result.model.P, c.shaping);
    if (out.result.status != TrainStatus::Failed && out.result.model.k() > 0)
      out.arrival = calibrate_arrival(out.result.model, out.prepared, c.shaping);
    ch.train_cost = out.result.final_cost;
    ch.status = to_string(out.result.status);
    out.k = ch.k;
    out.em_seconds = ch.seconds;
    out.em_iterations = gm[static_cast<std::size_t>(best)].iterations;
    out.selection_seconds = since(ts0);
    out.seconds = since(t0);
    return out;
  }

  // Cross-validation: folds of demos dealt round-robin; each fold's training set and held-out demos are prepared
  // once, with the target of the whole set (so every model shares it).
  const int F = std::min(c.max_folds, n_demos);
  sel.folds = F;
  struct Fold {
    TrainingSet ts;
    DemoSet prepared, heldout;
  };
  std::vector<Fold> folds(static_cast<std::size_t>(F));
  for (int f = 0; f < F; ++f) {
    DemoSet train, test;
    train.name = test.name = demos.name;
    train.units = test.units = demos.units;
    train.frame = test.frame = demos.frame;
    for (int i = 0; i < n_demos; ++i) (i % F == f ? test : train).demos.push_back(demos.demos[static_cast<std::size_t>(i)]);
    Fold& fo = folds[static_cast<std::size_t>(f)];
    fo.ts = preprocess(train, pp);
    PreprocessOptions all = pp;
    all.subsample = 1;
    fo.prepared = prepare_demos(train, all);
    fo.heldout = prepare_demos(test, all);
    fo.heldout.units = demos.units;
  }
  // Tasks: for every candidate its full fit and one fit per fold; large K first (they take longest).
  struct Task {
    int cand, fold;  // fold −1: the full fit
  };
  std::vector<Task> tasks;
  for (int i = nc - 1; i >= 0; --i)
    for (int f = -1; f < F; ++f) tasks.push_back({i, f});
  std::vector<HeldOut> held(static_cast<std::size_t>(nc * F));
  std::vector<std::string> fold_failure(static_cast<std::size_t>(nc));
  std::vector<double> task_seconds(tasks.size(), 0.0);
  std::mutex failure_mutex;
  parallel_for(static_cast<int>(tasks.size()), threads, [&](int ti) {
    const Task t = tasks[static_cast<std::size_t>(ti)];
    const Candidate& cd = sel.candidates[static_cast<std::size_t>(t.cand)];
    const auto tt = Clock::now();
    if (t.fold < 0) {
      full[static_cast<std::size_t>(t.cand)] = fit_one(ts, out.prepared, cd.k, cd.stability, c, shared_progress, demos.name);
    } else {
      const Fold& fo = folds[static_cast<std::size_t>(t.fold)];
      std::string why;
      if (min_points_for(cd.k, 2 * d) > fo.ts.size()) {
        why = "fold " + std::to_string(t.fold) + " has too few samples for K = " + std::to_string(cd.k);
      } else {
        const Fit f = fit_one(fo.ts, fo.prepared, cd.k, cd.stability, c, shared_progress, demos.name);
        if (f.result.status == TrainStatus::Failed || f.result.model.k() == 0)
          why = "fold " + std::to_string(t.fold) + ": " + f.result.message;
        else
          held[static_cast<std::size_t>(t.cand * F + t.fold)] = score(f.result.model, fo.heldout);
      }
      if (!why.empty()) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        std::string& w = fold_failure[static_cast<std::size_t>(t.cand)];
        if (w.empty()) w = why;
      }
    }
    task_seconds[static_cast<std::size_t>(ti)] = since(tt);
  });
  for (std::size_t ti = 0; ti < tasks.size(); ++ti) cand_seconds[static_cast<std::size_t>(tasks[ti].cand)] += task_seconds[ti];

  // The curve, then the choice: per mode the smallest K within (1 + tol) of that mode's best; then the best mode.
  double rms_speed = 0.0;  // of the training demos: the scale of "clearly worse" in the local-minimum guard below
  {
    long n = 0;
    for (const Demo& dm : out.prepared.demos) {
      rms_speed += dm.vel.squaredNorm();
      n += dm.vel.cols();
    }
    rms_speed = n > 0 ? std::sqrt(rms_speed / static_cast<double>(n)) : 0.0;
  }
  for (int i = 0; i < nc; ++i) {
    Candidate& cd = sel.candidates[static_cast<std::size_t>(i)];
    const Fit& f = full[static_cast<std::size_t>(i)];
    cd.seconds = cand_seconds[static_cast<std::size_t>(i)];
    cd.train_cost = f.result.final_cost;
    cd.status = to_string(f.result.status);
    HeldOut h;
    for (int fo = 0; fo < F; ++fo) {
      const HeldOut& x = held[static_cast<std::size_t>(i * F + fo)];
      h.sq += x.sq;
      h.points += x.points;
      h.sea += x.sea;
      h.demos += x.demos;
      h.reached += x.reached;
    }
    cd.ok = f.result.status != TrainStatus::Failed && f.result.model.k() > 0 && fold_failure[static_cast<std::size_t>(i)].empty();
    if (!fold_failure[static_cast<std::size_t>(i)].empty()) cd.status += "; " + fold_failure[static_cast<std::size_t>(i)];
    cd.heldout_vrmse = h.points > 0 ? std::sqrt(h.sq / static_cast<double>(h.points)) : std::numeric_limits<double>::infinity();
    cd.heldout_sea = h.demos > 0 ? h.sea / h.demos : std::numeric_limits<double>::infinity();
    cd.heldout_reached = h.reached;
    cd.criterion = c.criterion == SelectionCriterion::Sea ? cd.heldout_sea : cd.heldout_vrmse;
    if (cd.ok) {
      // The full fit on the demos it saw must do at least as well as the fold fits on demos they did not see.
      const HeldOut own = score_velocities(f.result.model, out.prepared);
      cd.train_vrmse = own.points > 0 ? std::sqrt(own.sq / static_cast<double>(own.points)) : 0.0;
      if (cd.train_vrmse > 1.25 * cd.heldout_vrmse && cd.train_vrmse - cd.heldout_vrmse > 0.1 * rms_speed) {
        cd.ok = false;
        cd.status += "; not chosen: its fit on all demos has a larger error on them than the folds on unseen demos";
      }
    }
    if (!cd.ok || !std::isfinite(cd.criterion)) cd.criterion = std::numeric_limits<double>::infinity();
  }
  int chosen = -1;
  for (StabilityMode m : modes) {
    double best = std::numeric_limits<double>::infinity();
    for (const Candidate& cd : sel.candidates)
      if (cd.stability == m) best = std::min(best, cd.criterion);
    if (!std::isfinite(best)) continue;
    int pick = -1;
    for (int i = 0; i < nc && pick < 0; ++i) {
      const Candidate& cd = sel.candidates[static_cast<std::size_t>(i)];
      if (cd.stability == m && cd.criterion <= (1.0 + c.selection_tolerance) * best) pick = i;
    }
    if (chosen < 0 || sel.candidates[static_cast<std::size_t>(pick)].criterion < sel.candidates[static_cast<std::size_t>(chosen)].criterion)
      chosen = pick;
  }
  if (chosen < 0) {  // no candidate survived its folds: the best full fit, if any gave a model
    sel.note += std::string(sel.note.empty() ? "" : "; ") + "no candidate completed every fold";
    for (int i = 0; i < nc; ++i)
      if (full[static_cast<std::size_t>(i)].result.model.k() > 0 &&
          (chosen < 0 || full[static_cast<std::size_t>(i)].result.final_cost < full[static_cast<std::size_t>(chosen)].result.final_cost))
        chosen = i;
    if (chosen < 0) chosen = 0;
  }
  sel.chosen = chosen;
  out.result = std::move(full[static_cast<std::size_t>(chosen)].result);
  out.k = sel.candidates[static_cast<std::size_t>(chosen)].k;
  out.em_seconds = full[static_cast<std::size_t>(chosen)].em_seconds;
  out.em_iterations = full[static_cast<std::size_t>(chosen)].em_iterations;
  out.arrival = full[static_cast<std::size_t>(chosen)].arrival;
  out.selection_seconds = since(ts0);
  out.seconds = since(t0);
  return out;
}

DemoSet prepare_like_training(const DemoSet& demos, const TrainConfig& c, const Eigen::VectorXd& target) {
  PreprocessOptions p = c.preprocess;
  p.target = target;
  DemoSet s = prepare_demos(demos, p);
  s.name = demos.name;
  return s;
}


}  // namespace pbd::seds
