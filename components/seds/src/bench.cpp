// pbd::seds — training one motion end to end, evaluating, and benchmark protocols (see bench.hpp).
#include "pbd/seds/bench.hpp"

#include "pbd/seds/ds.hpp"
#include "pbd/seds/gmm.hpp"
#include "pbd/seds/io.hpp"
#include "pbd/seds/metrics.hpp"
#include "pbd/seds/model_io.hpp"
#include "pbd/seds/preprocess.hpp"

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

std::map<std::string, double> metrics_map(const MetricsReport& r) {
  const DemoMetrics& m = r.mean;
  return {{"vrmse", m.vrmse},
          {"vrmse_per_dim", m.vrmse_per_dim},
          {"direction_error", m.direction_error},
          {"swept_area", m.swept_area},
          {"dtw", m.dtw},
          {"dtw_per_length", m.dtw_per_length},
          {"frechet", m.frechet},
          {"final_error", m.final_error},
          {"time_to_converge", m.time_to_converge},
          {"converged", m.converged ? 1.0 : 0.0},
          {"stability_margin", r.stability_margin},
          {"demos", static_cast<double>(r.per_demo.size())}};
}

ModelFile model_file(const TrainOutcome& out, const TrainConfig& c, const MetricsReport* metrics,
                     const std::map<std::string, std::string>& options) {
  ModelFile f;
  f.model = out.result.model;
  TrainingInfo& t = f.training;
  t.k = out.k;
  t.seed = c.seed;
  t.objective = to_string(c.seds.objective);
  t.stability = to_string(out.result.model.k() > 0 ? out.result.model.stability : c.seds.stability);
  t.solver = out.result.solver.empty() ? f.model.solver : out.result.solver;
  t.preprocessing = out.training.preprocessing;
  const SedsOptions& s = c.seds;
  std::string ksel = "given";
  if (c.k == 0) {
    ksel = std::string(to_string(out.selection.method)) + " " + std::to_string(c.k_min) + ".." + std::to_string(c.k_max);
    if (out.selection.folds > 0) ksel += ", " + std::to_string(out.selection.folds) + " folds";
    if (!out.selection.note.empty()) ksel += " (" + out.selection.note + ")";
  }
  t.options = {{"k_selection", ksel},
               {"em_restarts", std::to_string(c.em_restarts)},
               {"shaping_factors", "max_speed " + num(c.shaping.max_speed_factor, 6) + ", onset " + num(c.shaping.onset_factor, 6) +
                                       ", min_rate " + num(c.shaping.min_rate_factor, 6) + ", rate_radius " +
                                       num(c.shaping.rate_radius_factor, 6) + ", approach_rate " +
                                       num(c.shaping.approach_rate_factor, 6) + ", arrival_horizon " +
                                       num(c.shaping.arrival_horizon, 6)},
               {"arrival", out.arrival.demos > 0 ? out.arrival.note() : std::string("not checked")},
               {"max_iterations", std::to_string(s.max_iterations)},
               {"restarts", std::to_string(s.restarts)},
               {"tolerance", num(s.tolerance, 6)},
               {"margin", num(s.margin, 6)},
               {"time_limit_s", num(s.time_limit_s, 6)},
               {"status", to_string(out.result.status)},
               {"iterations", std::to_string(out.result.iterations)},
               {"evaluations", std::to_string(out.result.evaluations)},
               {"training_seconds", num(out.seconds, 6)},
               {"final_cost", num(out.result.final_cost, 10)},
               {"preprocess_options", describe(c.preprocess)}};
  for (const auto& [k, v] : options) t.options[k] = v;
  if (metrics) f.metrics = metrics_map(*metrics);
  return f;
}

std::string selection_markdown(const ModelSelection& sel, const std::string& units) {
  if (sel.empty()) return "";
  const std::string u = units.empty() ? "unit" : units;
  std::ostringstream o;
  const bool cv = sel.method == Selection::CrossValidation;
  if (cv) {
    o << "K selection by cross-validation over " << sel.folds << " folds of demos (each candidate fitted without the fold's "
      << "demos and scored on them); criterion: held-out "
      << (sel.criterion == SelectionCriterion::Sea ? "SEA [" + u + "²]" : "Vrmse [" + u + "/s]")
      << ", the smallest K within tolerance of the best of its stability mode wins";
  } else {
    o << "K selection by BIC of the EM mixture over [x; ẋ] (seed report eq. 11, lower is better)";
  }
  if (!sel.note.empty()) o << " — " << sel.note;
  o << ":\n\n";
  if (cv) {
    o << "| stability | K | held-out Vrmse [" << u << "/s] | held-out SEA [" << u << "²] | held-out reached | full fit Vrmse ["
      << u << "/s] | train cost | time [s] | status |\n|---|---|---|---|---|---|---|---|---|\n";
  } else {
    o << "| stability | K | BIC | time [s] | status |\n|---|---|---|---|---|\n";
  }
  for (std::size_t i = 0; i < sel.candidates.size(); ++i) {
    const Candidate& cd = sel.candidates[i];
    const std::string mark = static_cast<int>(i) == sel.chosen ? " ◀" : "";
    o << "| " << to_string(cd.stability) << " | " << cd.k << mark << " | ";
    if (cv)
      o << num(cd.heldout_vrmse) << " | " << num(cd.heldout_sea) << " | " << cd.heldout_reached << " | " << num(cd.train_vrmse)
        << " | " << num(cd.train_cost, 6) << " | ";
    else
      o << num(cd.criterion, 7) << " | ";
    o << num(cd.seconds, 3) << " | " << cd.status << " |\n";
  }
  return o.str();
}

std::string selection_line(const ModelSelection& sel) {
  std::ostringstream o;
  bool modes = false;
  for (const Candidate& cd : sel.candidates) modes = modes || cd.stability != sel.candidates.front().stability;
  for (std::size_t i = 0; i < sel.candidates.size(); ++i) {
    const Candidate& cd = sel.candidates[i];
    o << (i ? ", " : "") << (modes ? to_string(cd.stability) + " " : std::string()) << "K=" << cd.k << " "
      << (cd.ok ? num(cd.criterion) : std::string("failed")) << (static_cast<int>(i) == sel.chosen ? " ◀" : "");
  }
  return o.str();
}

std::string metrics_markdown(const MetricsReport& r, const DemoSet& demos, const std::string& units) {
  std::ostringstream o;
  const std::string u = units.empty() ? "unit" : units;
  o << "| demo | source | points | Vrmse [" << u << "/s] | Vrmse/dim [" << u << "/s] | ė | SEA [" << u << "²] | DTW [" << u
    << "] | DTW/length | Fréchet [" << u << "] | final-point error [" << u << "] | converged in [s] | reached in [T] |\n"
    << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  const auto conv = [](const DemoMetrics& m) { return m.converged ? num(m.time_to_converge) : std::string("no"); };
  const auto reach = [](const DemoMetrics& m) { return m.reached ? num(m.reach_ratio, 3) : std::string("no"); };
  const auto cells = [&](const DemoMetrics& m) {
    o << num(m.vrmse) << " | " << num(m.vrmse_per_dim) << " | " << num(m.direction_error, 3) << " | " << num(m.swept_area) << " | "
      << num(m.dtw) << " | " << num(m.dtw_per_length, 3) << " | " << num(m.frechet) << " | " << num(m.final_error) << " | "
      << conv(m) << " | ";
  };
  for (std::size_t i = 0; i < r.per_demo.size(); ++i) {
    const DemoMetrics& m = r.per_demo[i];
    o << "| " << i << " | " << (i < demos.demos.size() ? demos.demos[i].source : "") << " | " << m.points << " | ";
    cells(m);
    o << reach(m) << " |\n";
  }
  const DemoMetrics& m = r.mean;
  o << "| **overall** | " << r.per_demo.size() << " demos | " << m.points << " | ";
  cells(m);
  o << r.reached << "/" << r.per_demo.size() << (r.reached > 0 ? ", worst " + num(m.reach_ratio, 3) : std::string()) << " |\n";
  o << "\ndefinitions of components/seds/include/pbd/seds/metrics.hpp: Vrmse = sqrt(mean ‖f(ξ) − ξ̇‖²), Vrmse/dim (LPV-DS "
       "definition) and ė = mean |1 − cos∠(f, ξ̇)| pooled over all points (ė skips points at rest); SEA (Euler reproduction from "
       "the demo's first point on its own time grid), DTW (unnormalised), Fréchet and final-point error ‖x̂(T) − target‖: mean "
       "per demo; reached in = time for the RK4 reproduction from the demo's start to come within max(1 mm, 1 % of the path "
       "length) of the target, in demo durations T (\"no\": not within 2 T). Stability margin "
    << num(r.stability_margin, 3) << ".\n";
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

std::string describe(const PreprocessOptions& p) {
  std::ostringstream o;
  switch (p.velocity) {
    case VelocityMethod::ForwardDifference: o << "velocities by forward differences"; break;
    case VelocityMethod::SavitzkyGolay:
      o << "velocities by Savitzky–Golay (window " << p.sg_window << ", order " << p.sg_order
        << (p.sg_smooth_positions ? ", positions smoothed" : "") << ")";
      break;
    case VelocityMethod::Recorded: o << "recorded velocities"; break;
  }
  if (p.trim_speed > 0) o << ", still ends trimmed below " << num(p.trim_speed, 3) << "× peak speed";
  if (p.resample != ResampleMode::None)
    o << ", resampled to " << p.resample_points << " points uniformly in " << (p.resample == ResampleMode::Time ? "time" : "arc length");
  if (p.target.size() > 0) {
    o << ", target (";
    for (Eigen::Index i = 0; i < p.target.size(); ++i) o << (i ? ", " : "") << num(p.target(i), 6);
    o << ")";
  } else {
    o << ", target = mean end point";
  }
  if (p.end_tolerance > 0) o << " (ends within " << num(p.end_tolerance, 3) << "× extent)";
  if (p.shift_to_target) o << ", demos shifted to end at the target";
  switch (p.scale_mode) {
    case ScaleMode::None: o << ", no scaling"; break;
    case ScaleMode::Rms: o << ", scale = RMS distance to the target"; break;
    case ScaleMode::MaxDistance: o << ", scale = max distance to the target"; break;
    case ScaleMode::Fixed: o << ", scale " << num(p.fixed_scale, 6); break;
  }
  if (p.subsample > 1) o << ", every " << p.subsample << "th sample trained on";
  return o.str();
}

BenchOptions with_dataset_defaults(BenchOptions o) {
  if (o.dataset == BenchDataset::Lair) {
    PreprocessOptions& p = o.train.preprocess;
    p.shift_to_target = true;
    p.end_tolerance = 0.0;
    p.velocity = VelocityMethod::SavitzkyGolay;
    p.sg_window = 15;
    p.sg_order = 3;
    p.sg_smooth_positions = true;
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

std::string protocol_name(const BenchProtocol& p) {
  return p.train == 0 ? "all" : "split:" + std::to_string(p.train) + "/" + std::to_string(p.test);
}

}  // namespace

BenchReport run_bench(const BenchOptions& options, const std::function<void(int, int, const BenchRow&)>& on_motion,
                      const ProgressCallback& progress) {
  BenchReport rep;
  rep.options = options.dataset_defaults ? with_dataset_defaults(options) : options;
  rep.options.dataset_defaults = false;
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
      test.frame = all.frame;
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
      r.selection = out.selection;
      r.seconds = out.seconds;
      r.em_seconds = out.em_seconds;
      r.seds_seconds = out.result.seconds;
      r.evaluations = out.result.evaluations;
      r.stability_margin = out.result.stability_margin;
      r.solver = out.result.solver;
      r.status = to_string(out.result.status);
      if (out.result.status == TrainStatus::Failed) r.status += ": " + out.result.message;
      r.arrival = out.arrival;
      if (out.arrival.raised)
        r.status += "; shaping raised for arrival: floor " + num(out.arrival.floor_factor, 3) + "/T_ref, approach " +
                    num(out.arrival.approach_factor, 3) + "/T_ref";
      if (out.result.status != TrainStatus::Failed && out.result.model.k() > 0) {
        const DsModel& m = out.result.model;
        const MetricsReport tr = evaluate(m, out.prepared, o.metrics);
        const MetricsReport te = test.demos.empty() ? tr : evaluate(m, prepare_like_training(test, o.train, m.target), o.metrics);
        r.train = tr.mean;
        r.test = te.mean;
        r.reached = te.reached;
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
  int n = 0;                      // trained motions
  BenchRow mean;                  // per-motion figures averaged (each motion weighs the same); margin: the worst
  int converged = 0;              // motions whose test reproductions all converged
  int reached = 0, demos = 0;     // test demos reached in time, of all test demos
};

void add_metrics(DemoMetrics& dst, const DemoMetrics& src, double w) {
  dst.points += src.points;
  dst.vrmse += w * src.vrmse;
  dst.vrmse_per_dim += w * src.vrmse_per_dim;
  dst.direction_error += w * src.direction_error;
  dst.swept_area += w * src.swept_area;
  dst.dtw += w * src.dtw;
  dst.dtw_per_length += w * src.dtw_per_length;
  dst.frechet += w * src.frechet;
  dst.final_error += w * src.final_error;
}

// Mean over trained motions of each per-motion figure (so each motion weighs the same).
Overall overall_of(const BenchReport& rep) {
  Overall a;
  for (const auto& r : rep.rows) a.n += r.ok ? 1 : 0;
  BenchRow& m = a.mean;
  m.stability_margin = -std::numeric_limits<double>::infinity();
  m.test.reach_ratio = 0.0;
  if (a.n == 0) return a;
  const double w = 1.0 / a.n;
  for (const auto& r : rep.rows) {
    if (!r.ok) continue;
    add_metrics(m.train, r.train, w);
    add_metrics(m.test, r.test, w);
    a.converged += r.test.converged ? 1 : 0;
    a.reached += r.reached;
    a.demos += r.n_test;
    m.test.reach_ratio = std::max(m.test.reach_ratio, r.test.reach_ratio);
    m.seconds += w * r.seconds;
    m.em_seconds += w * r.em_seconds;
    m.seds_seconds += w * r.seds_seconds;
    m.evaluations += r.evaluations;
    m.stability_margin = std::max(m.stability_margin, r.stability_margin);
  }
  m.evaluations = static_cast<int>(std::lround(m.evaluations * w));
  return a;
}

std::string header_text(const BenchReport& rep) {
  const auto& o = rep.options;
  const auto& t = o.train;
  std::string solvers;
  for (const auto& r : rep.rows)
    if (!r.solver.empty() && solvers.find(r.solver) == std::string::npos) solvers += (solvers.empty() ? "" : ", ") + r.solver;
  std::ostringstream h;
  h << "Dataset: " << to_string(o.dataset) << " (folder " << o.data_dir << "). Protocol: " << protocol_name(o.protocol) << " — "
    << describe(o.protocol) << ". Training: objective " << to_string(t.seds.objective) << ", stability " << [&] {
         if (t.stability_candidates.size() <= 1)
           return std::string(to_string(t.stability_candidates.empty() ? t.seds.stability : t.stability_candidates.front()));
         std::string m = "chosen among";
         for (StabilityMode c : t.stability_candidates) m += std::string(" ") + to_string(c);
         return m;
       }() << ", solver " << to_string(t.seds.solver)
    << (solvers.empty() || solvers == to_string(t.seds.solver) ? "" : " (ran: " + solvers + ")") << ", K "
    << (t.k > 0 ? std::to_string(t.k)
                : std::string("by ") + to_string(t.selection) + " in " + std::to_string(t.k_min) + ".." + std::to_string(t.k_max))
    << ", max " << t.seds.max_iterations << " iterations, cost tolerance " << t.seds.tolerance << ", fit on "
    << (t.max_training_points > 0 ? "at most " + std::to_string(t.max_training_points) + " samples" : std::string("every sample"))
    << ", EM tolerance " << t.em_tolerance << ", shaping: speed limit "
    << (t.shaping.max_speed_factor > 0 ? num(t.shaping.max_speed_factor, 3) + "× v_ref" : std::string("none")) << ", speed floor "
    << (t.shaping.min_rate_factor > 0 ? num(t.shaping.min_rate_factor, 3) + "/T_ref" : std::string("none")) << ", approach "
    << (t.shaping.approach_rate_factor > 0 ? num(t.shaping.approach_rate_factor, 3) + "/T_ref" : std::string("none"))
    << (t.shaping.arrival_horizon > 0 ? ", raised where a training demo does not arrive within " +
                                            num(t.shaping.arrival_horizon, 3) + " T"
                                      : std::string(", no arrival calibration"))
    << ", seed " << t.seed << ". Preprocessing: " << describe(t.preprocess)
    << "; test demos get the same preprocessing with the model's target.";
  return h.str();
}


// One column of the tables: Markdown header, CSV name, and the cell of a row (Markdown and CSV precision).
struct Column {
  const char* md;
  const char* csv;
  bool split_only;  // only shown (Markdown) under a split protocol; CSV always has it
  std::function<std::string(const BenchRow&, int prec)> cell;
};

std::vector<Column> metric_columns() {
  const auto metric = [](double DemoMetrics::*f, bool test) {
    return [f, test](const BenchRow& r, int prec) { return num((test ? r.test : r.train).*f, prec); };
  };
  return {
      {"Vrmse train", "vrmse_train", false, metric(&DemoMetrics::vrmse, false)},
      {"Vrmse test", "vrmse_test", true, metric(&DemoMetrics::vrmse, true)},
      {"Vrmse/dim train", "vrmse_per_dim_train", false, metric(&DemoMetrics::vrmse_per_dim, false)},
      {"Vrmse/dim test", "vrmse_per_dim_test", true, metric(&DemoMetrics::vrmse_per_dim, true)},
      {"ė train", "direction_error_train", false, metric(&DemoMetrics::direction_error, false)},
      {"ė test", "direction_error_test", true, metric(&DemoMetrics::direction_error, true)},
      {"SEA", "swept_area", false, metric(&DemoMetrics::swept_area, true)},
      {"DTW", "dtw", false, metric(&DemoMetrics::dtw, true)},
      {"DTW/length", "dtw_per_length", false, metric(&DemoMetrics::dtw_per_length, true)},
      {"Fréchet", "frechet", false, metric(&DemoMetrics::frechet, true)},
      {"final", "final_error", false, metric(&DemoMetrics::final_error, true)},
  };
}

std::vector<Column> run_columns() {
  return {
      {"EM [s]", "em_seconds", false, [](const BenchRow& r, int prec) { return num(r.em_seconds, prec); }},
      {"SEDS [s]", "seds_seconds", false, [](const BenchRow& r, int prec) { return num(r.seds_seconds, prec); }},
      {"total [s]", "seconds", false, [](const BenchRow& r, int prec) { return num(r.seconds, prec); }},
      {"evaluations", "evaluations", false, [](const BenchRow& r, int) { return std::to_string(r.evaluations); }},
      {"margin", "stability_margin", false, [](const BenchRow& r, int prec) { return num(r.stability_margin, prec); }},
  };
}

}  // namespace

std::string bench_markdown(const BenchReport& rep) {
  std::ostringstream o;
  const bool split = rep.options.protocol.train > 0;
  o << "# SEDS benchmark: " << to_string(rep.options.dataset) << ", protocol " << protocol_name(rep.options.protocol) << "\n\n"
    << header_text(rep) << "\n\n"
    << "Metrics (components/seds/include/pbd/seds/metrics.hpp), in the data's unit: Vrmse = sqrt(mean ‖f(ξ) − ξ̇‖²) over all points "
       "[unit/s]; Vrmse/dim = mean over points of sqrt(mean over dimensions of the squared error) (the LPV-DS/ds-opt definition) "
       "[unit/s]; ė = mean |1 − cos∠(f, ξ̇)| over all points not at rest; SEA = swept error area per demo (Euler reproduction "
       "from the demo's first point on its own time grid) [unit²]; DTW (unnormalised, Euclidean) [unit] and DTW/length "
       "(divided by the demo's path length); discrete Fréchet [unit]; final = ‖x̂(T) − target‖ [unit]; conv = "
       "reproductions that converge (RK4, 10× the demo's duration, tolerance 1e-3 × start distance); EM = k-means + EM "
       "initialisation (and K selection), SEDS = the optimiser, total = both with preprocessing [s]; margin = max_k λ_max(A_k + "
       "A_kᵀ), or max_k λ_max(A_kᵀP + P A_k) for a learned Lyapunov matrix P (< 0: stable). Reference velocities: those of the "
       "preprocessing. SEA, DTW, Fréchet, final: mean per "
    << (split ? "test " : "") << "demo.\n\n";
  std::vector<Column> cols;
  for (const auto& c : metric_columns())
    if (split || !c.split_only) cols.push_back(c);
  const std::vector<Column> runs = run_columns();
  o << "| motion | unit | K | train/test demos |";
  for (const auto& c : cols) o << " " << (split ? c.md : std::string(c.md).substr(0, std::string(c.md).find(" train"))) << " |";
  o << " conv | reach ≤" << num(rep.options.metrics.reach_horizon, 3) << "T (worst t/T) |";
  for (const auto& c : runs) o << " " << c.md << " |";
  o << " status |\n|---|---|---|---|";
  for (std::size_t i = 0; i < cols.size() + 2 + runs.size(); ++i) o << "---|";
  o << "---|\n";
  const auto line = [&](const std::string& name, const std::string& unit, const std::string& k, const std::string& demos,
                        const BenchRow& r, bool ok, const std::string& conv, const std::string& reach, const std::string& status) {
    o << "| " << name << " | " << unit << " | " << k << " | " << demos << " |";
    for (const auto& c : cols) o << " " << (ok ? c.cell(r, 4) : "—") << " |";
    o << " " << conv << " | " << reach << " |";
    for (const auto& c : runs) {
      const bool shown = ok || (r.seconds > 0 && std::string(c.csv).find("seconds") != std::string::npos);
      o << " " << (shown ? c.cell(r, 3) : "—") << " |";
    }
    o << " " << status << " |\n";
  };
  const auto reach_cell = [](int reached, int n, double worst) {
    return std::to_string(reached) + "/" + std::to_string(n) + (std::isfinite(worst) ? " (" + num(worst, 3) + ")" : "");
  };
  for (const auto& r : rep.rows)
    line(r.motion, r.units, r.k ? std::to_string(r.k) : "—", std::to_string(r.n_train) + "/" + std::to_string(r.n_test), r,
         r.ok, r.ok ? (r.test.converged ? "yes" : "no") : "—", r.ok ? reach_cell(r.reached, r.n_test, r.test.reach_ratio) : "—",
         r.status);
  const Overall a = overall_of(rep);
  if (a.n > 0)
    line("**overall (mean of " + std::to_string(a.n) + ")**", "", "", "", a.mean, true,
         std::to_string(a.converged) + "/" + std::to_string(a.n), reach_cell(a.reached, a.demos, a.mean.test.reach_ratio),
         std::to_string(a.n) + "/" + std::to_string(rep.rows.size()) + " trained");
  o << "\nThe overall row averages the per-motion figures (each motion weighs the same; units differ between motions only if "
       "the folder mixes them); its margin is the worst (largest) over motions.\n";
  bool curves = false;
  for (const auto& r : rep.rows) curves = curves || !r.selection.empty();
  if (curves) {
    const auto& t = rep.options.train;
    o << "\nK selection (" << to_string(t.selection)
      << (t.selection == Selection::CrossValidation
              ? std::string(", criterion held-out ") + (t.criterion == SelectionCriterion::Sea ? "SEA" : "Vrmse") +
                    " over the training demos' folds, tolerance " + num(100 * t.selection_tolerance, 3) + " %"
              : std::string(", BIC of the EM mixture"))
      << "; ◀ chosen):\n\n";
    for (const auto& r : rep.rows)
      if (!r.selection.empty())
        o << "- " << r.motion << ": " << selection_line(r.selection) << (r.selection.note.empty() ? "" : " (" + r.selection.note + ")")
          << "\n";
  }
  return o.str();
}

std::string bench_csv(const BenchReport& rep) {
  std::ostringstream o;
  std::string head = header_text(rep);
  std::replace(head.begin(), head.end(), '\n', ' ');
  o << "# " << head << "\n";
  const std::vector<Column> cols = metric_columns(), runs = run_columns();
  o << "motion,unit,k,n_train,n_test";
  for (const auto& c : cols) o << "," << c.csv;
  o << ",converged,reached,reach_ratio_worst";
  for (const auto& c : runs) o << "," << c.csv;
  o << ",solver,status\n";
  const auto q = [](std::string s) {
    std::replace(s.begin(), s.end(), '"', '\'');
    return "\"" + s + "\"";
  };
  const auto row = [&](const std::string& name, const std::string& unit, int k, int ntr, int nte, const BenchRow& r, bool ok,
                       const std::string& conv, int reached, const std::string& solver, const std::string& status) {
    o << name << "," << unit << "," << k << "," << ntr << "," << nte;
    for (const auto& c : cols) o << "," << (ok ? c.cell(r, 8) : "");
    o << "," << (ok ? conv : "") << "," << (ok ? std::to_string(reached) : "") << "," << (ok ? num(r.test.reach_ratio, 6) : "");
    for (const auto& c : runs) {
      const bool shown = ok || (r.seconds > 0 && std::string(c.csv).find("seconds") != std::string::npos);
      o << "," << (shown ? c.cell(r, 6) : "");
    }
    o << "," << solver << "," << q(status) << "\n";
  };
  for (const auto& r : rep.rows)
    row(r.motion, r.units, r.k, r.n_train, r.n_test, r, r.ok, r.test.converged ? "1" : "0", r.reached, r.solver, r.status);
  const Overall a = overall_of(rep);
  if (a.n > 0)
    row("overall", "", 0, 0, a.demos, a.mean, true, std::to_string(a.converged), a.reached, "", std::to_string(a.n) + " trained");
  return o.str();
}

}  // namespace pbd::seds
