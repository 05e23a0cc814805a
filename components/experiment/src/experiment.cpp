// pbd::experiment — the experiment file: parsing, validation (file, line, key), expansion into cells.
#include "pbd/experiment/experiment.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

namespace pbd::experiment {

namespace fs = std::filesystem;
using seds::Error;

namespace {

std::string where(const std::string& file, int line, const std::string& key, const std::string& message) {
  std::ostringstream o;
  o << file;
  if (line > 0) o << ":" << line;
  o << ": ";
  if (!key.empty()) o << key << ": ";
  o << message;
  return o.str();
}

std::string join(const std::vector<std::string>& v, const char* sep = ", ") {
  std::string out;
  for (size_t i = 0; i < v.size(); ++i) out += (i ? sep : "") + v[i];
  return out;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// ----------------------------------------------------------------------------------------------------------
// Scalar conversions with the accepted range in the message (the loader adds file, line and key).

double to_number(const std::string& v, double lo, double hi) {
  char* end = nullptr;
  errno = 0;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || end != v.c_str() + v.size() || errno == ERANGE || !std::isfinite(x))
    throw Error("'" + v + "' is not a number");
  if (x < lo || x > hi) {
    std::ostringstream o;
    o << "'" << v << "' is out of range [" << lo << ", " << hi << "]";
    throw Error(o.str());
  }
  return x;
}

long long to_integer(const std::string& v, long long lo, long long hi) {
  char* end = nullptr;
  errno = 0;
  const long long x = std::strtoll(v.c_str(), &end, 10);
  if (v.empty() || end != v.c_str() + v.size() || errno == ERANGE) throw Error("'" + v + "' is not an integer");
  if (x < lo || x > hi)
    throw Error("'" + v + "' is out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return x;
}

bool to_bool(const std::string& v) {
  const std::string l = lower(v);
  if (l == "true" || l == "yes" || l == "on") return true;
  if (l == "false" || l == "no" || l == "off") return false;
  throw Error("'" + v + "' is not a boolean (true or false)");
}

seds::Solver to_solver(const std::string& s) {
  static const std::map<std::string, seds::Solver> names = {
      {"auto", seds::Solver::Auto},           {"ipopt", seds::Solver::Ipopt},
      {"cobyla", seds::Solver::NloptCobyla},  {"bobyqa", seds::Solver::NloptBobyqa},
      {"slsqp", seds::Solver::NloptSlsqp},    {"auglag", seds::Solver::NloptAuglagLbfgs},
      {"mma", seds::Solver::NloptMma},        {"ccsaq", seds::Solver::NloptCcsaq},
      {"lbfgs", seds::Solver::NloptLbfgs}};
  const auto it = names.find(lower(s));
  if (it != names.end()) return it->second;
  throw Error("unknown solver '" + s + "' (auto, ipopt, slsqp, mma, ccsaq, auglag, lbfgs, cobyla, bobyqa)");
}

seds::StabilityMode to_stability(const std::string& s) {
  const std::string l = lower(s);
  if (l == "constraint") return seds::StabilityMode::Constraint;
  if (l == "parametrised" || l == "parameterised") return seds::StabilityMode::Parametrised;
  if (l == "lyapunov") return seds::StabilityMode::Lyapunov;
  throw Error("unknown stability mode '" + s + "' (constraint, parametrised, lyapunov)");
}

// ----------------------------------------------------------------------------------------------------------
// The settings table: one entry per key, its section, description and how it is applied.

struct SettingDef {
  SettingInfo info;
  std::function<void(seds::TrainConfig&, const std::string&)> apply;
};

const std::vector<SettingDef>& setting_defs() {
  using C = seds::TrainConfig;
  static const std::vector<SettingDef> defs = {
      {{"objective", "train", "likelihood or mse"},
       [](C& c, const std::string& v) {
         const std::string l = lower(v);
         if (l == "likelihood") c.seds.objective = seds::Objective::Likelihood;
         else if (l == "mse") c.seds.objective = seds::Objective::Mse;
         else throw Error("unknown objective '" + v + "' (likelihood or mse)");
       }},
      {{"stability", "train", "constraint, parametrised or lyapunov"},
       [](C& c, const std::string& v) {
         c.seds.stability = to_stability(v);
         c.stability_candidates.clear();
       }},
      {{"solver", "train", "auto, ipopt, slsqp, mma, ccsaq, auglag, lbfgs, cobyla, bobyqa"},
       [](C& c, const std::string& v) { c.seds.solver = to_solver(v); }},
      {{"k", "train", "number of Gaussians 1..50, or auto (chosen by the selection)"},
       [](C& c, const std::string& v) { c.k = lower(v) == "auto" ? 0 : static_cast<int>(to_integer(v, 1, 50)); }},
      {{"k_max", "train", "selection range upper end 1..50"},
       [](C& c, const std::string& v) { c.k_max = static_cast<int>(to_integer(v, 1, 50)); }},
      {{"selection", "train", "cv or bic (how K is chosen with k: auto)"},
       [](C& c, const std::string& v) { c.selection = seds::parse_selection(v); }},
      {{"criterion", "train", "vrmse or sea (cross-validation's figure)"},
       [](C& c, const std::string& v) {
         const std::string l = lower(v);
         if (l == "vrmse") c.criterion = seds::SelectionCriterion::Vrmse;
         else if (l == "sea") c.criterion = seds::SelectionCriterion::Sea;
         else throw Error("unknown criterion '" + v + "' (vrmse or sea)");
       }},
      {{"seed", "train", "seed of k-means/EM and SEDS, 0..4294967295"},
       [](C& c, const std::string& v) { c.seed = static_cast<unsigned>(to_integer(v, 0, 4294967295LL)); }},
      {{"max_iterations", "train", "optimiser iterations per run, >= 1"},
       [](C& c, const std::string& v) { c.seds.max_iterations = static_cast<int>(to_integer(v, 1, 100000000)); }},
      {{"restarts", "train", "optimiser restarts 0..1000"},
       [](C& c, const std::string& v) { c.seds.restarts = static_cast<int>(to_integer(v, 0, 1000)); }},
      {{"tolerance", "train", "relative cost tolerance, (0, 1]"},
       [](C& c, const std::string& v) {
         c.seds.tolerance = to_number(v, 0.0, 1.0);
         if (!(c.seds.tolerance > 0)) throw Error("'" + v + "' must be > 0");
       }},
      {{"time_limit_s", "train", "wall-clock limit of one fit [s], 0 = none"},
       [](C& c, const std::string& v) { c.seds.time_limit_s = to_number(v, 0.0, 1e7); }},
      {{"constraint_form", "train", "eigenvalue or minors"},
       [](C& c, const std::string& v) {
         const std::string l = lower(v);
         if (l == "eigenvalue") c.seds.constraint_form = seds::ConstraintForm::Eigenvalue;
         else if (l == "minors") c.seds.constraint_form = seds::ConstraintForm::Minors;
         else throw Error("unknown constraint form '" + v + "' (eigenvalue or minors)");
       }},
      {{"max_points", "train", "fit on at most this many samples, 0 = all"},
       [](C& c, const std::string& v) { c.max_training_points = static_cast<int>(to_integer(v, 0, 1000000000)); }},
      {{"folds", "train", "cross-validation folds at most, >= 2"},
       [](C& c, const std::string& v) { c.max_folds = static_cast<int>(to_integer(v, 2, 1000)); }},
      {{"k_tolerance", "train", "selection parsimony tolerance, 0..10"},
       [](C& c, const std::string& v) { c.selection_tolerance = to_number(v, 0.0, 10.0); }},
      {{"em_restarts", "train", "k-means restarts of the EM initialisation, >= 1"},
       [](C& c, const std::string& v) { c.em_restarts = static_cast<int>(to_integer(v, 1, 1000)); }},
      {{"em_tolerance", "train", "EM tolerance [nats/point], 0..1"},
       [](C& c, const std::string& v) { c.em_tolerance = to_number(v, 0.0, 1.0); }},
      {{"max_speed_factor", "train", "speed limit / reference speed, 0 = none"},
       [](C& c, const std::string& v) { c.shaping.max_speed_factor = to_number(v, 0.0, 1e6); }},
      {{"speed_onset_factor", "train", "speed onset / reference speed, > 0"},
       [](C& c, const std::string& v) { c.shaping.onset_factor = to_number(v, 1e-6, 1e6); }},
      {{"min_rate_factor", "train", "speed floor x T_ref, 0 = none"},
       [](C& c, const std::string& v) { c.shaping.min_rate_factor = to_number(v, 0.0, 1e6); }},
      {{"approach_rate_factor", "train", "approach term x T_ref, 0 = none"},
       [](C& c, const std::string& v) { c.shaping.approach_rate_factor = to_number(v, 0.0, 1e6); }},
      {{"arrival_horizon", "train", "arrival calibration horizon in demo durations, 0 = off"},
       [](C& c, const std::string& v) { c.shaping.arrival_horizon = to_number(v, 0.0, 1e6); }},
      {{"shaping", "train", "false = no speed limit, floor, approach term or arrival calibration"},
       [](C& c, const std::string& v) {
         if (!to_bool(v)) {
           c.shaping.max_speed_factor = 0.0;
           c.shaping.min_rate_factor = 0.0;
           c.shaping.approach_rate_factor = 0.0;
           c.shaping.arrival_horizon = 0.0;
         }
       }},
      {{"velocity", "preprocess", "forward, savitzky_golay or recorded"},
       [](C& c, const std::string& v) {
         const std::string l = lower(v);
         if (l == "forward") c.preprocess.velocity = seds::VelocityMethod::ForwardDifference;
         else if (l == "savitzky_golay" || l == "sg") c.preprocess.velocity = seds::VelocityMethod::SavitzkyGolay;
         else if (l == "recorded") c.preprocess.velocity = seds::VelocityMethod::Recorded;
         else throw Error("unknown velocity method '" + v + "' (forward, savitzky_golay, recorded)");
       }},
      {{"sg_window", "preprocess", "Savitzky-Golay window [samples], odd, >= 3"},
       [](C& c, const std::string& v) {
         c.preprocess.sg_window = static_cast<int>(to_integer(v, 3, 100001));
         if (c.preprocess.sg_window % 2 == 0) throw Error("'" + v + "' must be odd");
       }},
      {{"sg_order", "preprocess", "Savitzky-Golay polynomial order 1..6"},
       [](C& c, const std::string& v) { c.preprocess.sg_order = static_cast<int>(to_integer(v, 1, 6)); }},
      {{"sg_smooth_positions", "preprocess", "true = positions replaced by the fitted polynomial"},
       [](C& c, const std::string& v) { c.preprocess.sg_smooth_positions = to_bool(v); }},
      {{"trim_speed", "preprocess", "trim still ends below this fraction of the peak speed, 0..1"},
       [](C& c, const std::string& v) { c.preprocess.trim_speed = to_number(v, 0.0, 1.0); }},
      {{"resample", "preprocess", "none, or samples per demo >= 3 (uniform in time), or arclength:N"},
       [](C& c, const std::string& v) {
         const std::string l = lower(v);
         if (l == "none") {
           c.preprocess.resample = seds::ResampleMode::None;
           c.preprocess.resample_points = 0;
         } else if (l.rfind("arclength:", 0) == 0) {
           c.preprocess.resample = seds::ResampleMode::ArcLength;
           c.preprocess.resample_points = static_cast<int>(to_integer(l.substr(10), 3, 10000000));
         } else {
           c.preprocess.resample = seds::ResampleMode::Time;
           c.preprocess.resample_points = static_cast<int>(to_integer(l, 3, 10000000));
         }
       }},
      {{"end_tolerance", "preprocess", "max end-point distance from the target (fraction), 0 = no check"},
       [](C& c, const std::string& v) { c.preprocess.end_tolerance = to_number(v, 0.0, 1e9); }},
      {{"shift_to_target", "preprocess", "true = each demo translated to end at the target"},
       [](C& c, const std::string& v) { c.preprocess.shift_to_target = to_bool(v); }},
      {{"scale", "preprocess", "rms, max, none or a positive number"},
       [](C& c, const std::string& v) {
         const std::string l = lower(v);
         if (l == "rms") c.preprocess.scale_mode = seds::ScaleMode::Rms;
         else if (l == "max") c.preprocess.scale_mode = seds::ScaleMode::MaxDistance;
         else if (l == "none") c.preprocess.scale_mode = seds::ScaleMode::None;
         else {
           double x = 0;
           try {
             x = to_number(v, 0.0, 1e300);
           } catch (const Error&) {
             throw Error("'" + v + "' is not a scale (rms, max, none or a positive number)");
           }
           if (!(x > 0)) throw Error("'" + v + "' must be > 0");
           c.preprocess.scale_mode = seds::ScaleMode::Fixed;
           c.preprocess.fixed_scale = x;
         }
       }},
      {{"subsample", "preprocess", "keep every n-th sample, >= 1"},
       [](C& c, const std::string& v) { c.preprocess.subsample = static_cast<int>(to_integer(v, 1, 1000000)); }},
  };
  return defs;
}

const SettingDef* find_setting(const std::string& name) {
  for (const auto& d : setting_defs())
    if (name == d.info.name) return &d;
  return nullptr;
}

std::vector<std::string> setting_names(const char* section = nullptr) {
  std::vector<std::string> out;
  for (const auto& d : setting_defs())
    if (!section || std::string(section) == d.info.section) out.emplace_back(d.info.name);
  return out;
}

// ----------------------------------------------------------------------------------------------------------
// The loader

struct Entry {
  std::string key;
  YAML::Node key_node;
  YAML::Node value;
};

int line_of(const YAML::Node& n) { return n.IsDefined() && n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }

class Loader {
public:
  Loader(std::string file, const LoadOptions& options) : file_(std::move(file)), options_(options) {
    base_ = fs::path(file_).parent_path();
  }

  Experiment run(const std::string& text);

private:
  std::string file_;
  fs::path base_;
  LoadOptions options_;

  [[noreturn]] void fail(const YAML::Node& n, const std::string& key, const std::string& msg) const {
    throw ExperimentError(file_, line_of(n), key, msg);
  }
  [[noreturn]] void fail(int line, const std::string& key, const std::string& msg) const {
    throw ExperimentError(file_, line, key, msg);
  }
  static std::string kind_of(const YAML::Node& n) {
    if (n.IsMap()) return "a map";
    if (n.IsSequence()) return "a list";
    if (!n.IsDefined() || n.IsNull()) return "nothing";
    return "`" + n.Scalar() + "`";
  }
  /// A value's mark, or its key's when the value is null.
  static const YAML::Node& at(const Entry& e) { return e.value.IsNull() ? e.key_node : e.value; }

  std::vector<Entry> entries(const YAML::Node& node, const std::string& key, const std::vector<std::string>& allowed) {
    std::vector<Entry> out;
    if (!node.IsDefined() || node.IsNull()) return out;
    if (!node.IsMap()) fail(node, key, "expected a map (key: value), got " + kind_of(node));
    std::map<std::string, int> seen;
    for (auto it = node.begin(); it != node.end(); ++it) {
      const std::string path_prefix = key.empty() ? "" : key + ".";
      if (!it->first.IsScalar()) fail(it->first, key, "map keys must be plain names");
      const std::string k = it->first.Scalar();
      if (std::find(allowed.begin(), allowed.end(), k) == allowed.end())
        fail(it->first, path_prefix + k, "unknown key `" + k + "`; allowed keys here: " + join(allowed));
      auto [pos, fresh] = seen.emplace(k, line_of(it->first));
      if (!fresh)
        fail(it->first, path_prefix + k, "duplicate key `" + k + "` (first given at line " + std::to_string(pos->second) + ")");
      out.push_back({k, it->first, it->second});
    }
    return out;
  }

  std::string scalar(const Entry& e, const std::string& key) {
    if (!e.value.IsScalar()) fail(at(e), key, "expected a value, got " + kind_of(e.value));
    return e.value.Scalar();
  }
  std::string scalar(const YAML::Node& n, const std::string& key) {
    if (!n.IsScalar()) fail(n, key, "expected a value, got " + kind_of(n));
    return n.Scalar();
  }
  template <class F>
  auto convert(const YAML::Node& n, const std::string& key, F f) {
    try {
      return f(scalar(n, key));
    } catch (const Error& e) {
      fail(n, key, e.what());
    }
  }
  /// A scalar or a list of scalars, as strings, with their nodes.
  std::vector<std::pair<std::string, YAML::Node>> words(const Entry& e, const std::string& key) {
    std::vector<std::pair<std::string, YAML::Node>> out;
    if (e.value.IsScalar()) {
      out.emplace_back(e.value.Scalar(), e.value);
    } else if (e.value.IsSequence()) {
      for (size_t i = 0; i < e.value.size(); ++i)
        out.emplace_back(scalar(e.value[i], key + "[" + std::to_string(i) + "]"), e.value[i]);
    } else {
      fail(at(e), key, "expected a value or a list of values, got " + kind_of(e.value));
    }
    if (out.empty()) fail(at(e), key, "the list is empty");
    return out;
  }

  void read_dataset(Experiment& ex, const YAML::Node& node, const std::string& key);
  void read_protocol(Experiment& ex, const Entry& e);
  Protocol parse_protocol_text(const Entry& e, const std::string& key);
  std::string expand(const std::string& text, const YAML::Node& n, const std::string& key);
  void read_settings(Experiment& ex, const Entry& e, const char* section, std::map<std::string, int>& lines);
  void read_sweep(Experiment& ex, const YAML::Node* grid, const YAML::Node* list, const YAML::Node* exclude,
                  const std::map<std::string, int>& fixed_lines);
  void read_metrics(Experiment& ex, const Entry& e);
  void read_aggregates(Experiment& ex, const Entry& e);
  void read_run(Experiment& ex, const Entry& e);
};

void Loader::read_dataset(Experiment& ex, const YAML::Node& node, const std::string& key) {
  static const std::vector<std::string> allowed = {"name", "kind", "path", "motions", "shapes", "dim", "demos",
                                                   "points", "rate_hz", "noise", "start_spread", "length_jitter",
                                                   "units_scale", "units", "seed", "dataset_defaults", "protocol"};
  const auto es = entries(node, key, allowed);
  if (!node.IsMap()) fail(node, key, "expected a map (kind, path, ...), got " + kind_of(node));
  Dataset d;
  d.line = line_of(node);
  const YAML::Node* kind_node = nullptr;
  const YAML::Node* path_node = nullptr;
  const Entry* motions = nullptr;
  for (const auto& e : es) {
    const std::string k = key + "." + e.key;
    if (e.key == "kind") {
      const std::string v = lower(scalar(e, k));
      if (v == "csv") d.kind = DatasetKind::Csv;
      else if (v == "helloworld") d.kind = DatasetKind::HelloWorld;
      else if (v == "lair") d.kind = DatasetKind::Lair;
      else if (v == "lasa") d.kind = DatasetKind::Lasa;
      else if (v == "synthetic") d.kind = DatasetKind::Synthetic;
      else fail(at(e), k, "unknown dataset kind '" + e.value.Scalar() + "' (csv, helloworld, lair, lasa, synthetic)");
      kind_node = &e.value;
    }
  }
  if (!kind_node) fail(node, key + ".kind", "missing (csv, helloworld, lair, lasa or synthetic)");
  const bool synth = d.kind == DatasetKind::Synthetic;
  for (const auto& e : es) {
    const std::string k = key + "." + e.key;
    const bool synth_only = e.key != "name" && e.key != "kind" && e.key != "path" && e.key != "motions" &&
                            e.key != "dataset_defaults" && e.key != "protocol";
    if (synth_only && !synth) fail(e.key_node, k, "only for kind: synthetic (this dataset is " + std::string(to_string(d.kind)) + ")");
    auto& s = d.synthetic;
    if (e.key == "name") d.name = scalar(e, k);
    else if (e.key == "protocol") {
      d.protocol = parse_protocol_text(e, k);
      d.own_protocol = true;
    } else if (e.key == "path") {
      if (synth) fail(e.key_node, k, "a synthetic dataset has no path (its motions are `shapes:`)");
      const fs::path p(expand(scalar(e, k), at(e), k));
      d.path = (p.is_absolute() ? p : base_ / p).lexically_normal().string();
      path_node = &e.value;
    } else if (e.key == "motions") {
      if (synth) fail(e.key_node, k, "a synthetic dataset names its motions with `shapes:`");
      motions = &e;
    } else if (e.key == "shapes") {
      motions = &e;
    } else if (e.key == "dataset_defaults") d.dataset_defaults = convert(e.value, k, to_bool);
    else if (e.key == "dim") s.dim = static_cast<int>(convert(e.value, k, [](const std::string& v) { return to_integer(v, 1, 7); }));
    else if (e.key == "demos") s.n_demos = static_cast<int>(convert(e.value, k, [](const std::string& v) { return to_integer(v, 1, 1000); }));
    else if (e.key == "points") s.points = static_cast<int>(convert(e.value, k, [](const std::string& v) { return to_integer(v, 3, 1000000); }));
    else if (e.key == "rate_hz") {
      s.rate_hz = convert(e.value, k, [](const std::string& v) { return to_number(v, 0.0, 1e6); });
      if (!(s.rate_hz > 0)) fail(e.value, k, "must be > 0");
    } else if (e.key == "noise") s.noise_std = convert(e.value, k, [](const std::string& v) { return to_number(v, 0.0, 1e6); });
    else if (e.key == "start_spread") s.start_spread = convert(e.value, k, [](const std::string& v) { return to_number(v, 0.0, 10.0); });
    else if (e.key == "length_jitter") s.length_jitter = convert(e.value, k, [](const std::string& v) { return to_number(v, 0.0, 0.9); });
    else if (e.key == "units_scale") {
      s.units_scale = convert(e.value, k, [](const std::string& v) { return to_number(v, 0.0, 1e9); });
      if (!(s.units_scale > 0)) fail(e.value, k, "must be > 0");
    } else if (e.key == "units") s.units = scalar(e, k);
    else if (e.key == "seed") s.seed = static_cast<std::uint64_t>(convert(e.value, k, [](const std::string& v) { return to_integer(v, 0, 4294967295LL); }));
  }
  if (synth) {
    if (!motions) fail(node, key + ".shapes", "missing (sshape, cshape, angle, spiral, line, linear)");
    for (const auto& [w, n] : words(*motions, key + ".shapes")) {
      try {
        seds::parse_synthetic_shape(w);
      } catch (const Error& err) {
        fail(n, key + ".shapes", err.what());
      }
      d.motions.push_back(lower(w));
    }
  } else {
    if (!path_node) fail(node, key + ".path", "missing (the folder of the motion files, relative to this file)");
    std::vector<std::string> wanted;
    std::vector<YAML::Node> wanted_nodes;
    if (motions)
      for (const auto& [w, n] : words(*motions, key + ".motions")) {
        wanted.push_back(w);
        wanted_nodes.push_back(n);
      }
    if (options_.check_data) {
      seds::BenchOptions b;
      b.dataset = d.kind == DatasetKind::Lasa ? seds::BenchDataset::Lasa : seds::BenchDataset::Csv;
      b.data_dir = d.path;
      try {
        const auto all = seds::bench_motions(b);
        if (wanted.empty()) d.motions = all;
        for (size_t i = 0; i < wanted.size(); ++i) {
          if (std::find(all.begin(), all.end(), wanted[i]) == all.end())
            fail(wanted_nodes[i], key + ".motions[" + std::to_string(i) + "]",
                 "no motion '" + wanted[i] + "' in " + d.path + " (it has: " + join(all) + ")");
          d.motions.push_back(wanted[i]);
        }
      } catch (const Error& err) {
        fail(*path_node, key + ".path", err.what());
      }
    } else {
      d.motions = wanted;
    }
  }
  std::set<std::string> seen;
  for (const auto& m : d.motions)
    if (!seen.insert(m).second) fail(motions ? at(*motions) : node, key + (synth ? ".shapes" : ".motions"), "motion '" + m + "' given twice");
  std::sort(d.motions.begin(), d.motions.end());
  if (d.name.empty())  // the kind for the named datasets, else the folder's name
    d.name = (d.kind == DatasetKind::Csv || d.kind == DatasetKind::Lasa) && !d.path.empty()
                 ? fs::path(d.path).filename().string()
                 : to_string(d.kind);
  for (const auto& other : ex.datasets)
    if (other.name == d.name)
      fail(node, key + ".name", "dataset name '" + d.name + "' is already used (line " + std::to_string(other.line) +
                                    "): give each dataset a distinct `name:`");
  ex.datasets.push_back(std::move(d));
}

void Loader::read_protocol(Experiment& ex, const Entry& e) { ex.protocol = parse_protocol_text(e, "protocol"); }

std::string Loader::expand(const std::string& text, const YAML::Node& n, const std::string& key) {
  std::string out;
  for (size_t i = 0; i < text.size();) {
    if (text.compare(i, 2, "${") != 0) {
      out += text[i++];
      continue;
    }
    const size_t close = text.find('}', i);
    if (close == std::string::npos) fail(n, key, "unclosed `${` in '" + text + "'");
    const std::string inner = text.substr(i + 2, close - i - 2);
    const size_t dflt = inner.find(":-");
    const std::string name = inner.substr(0, dflt);
    if (name.empty() || name.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_") != std::string::npos)
      fail(n, key, "`${" + inner + "}`: not a variable name");
    const char* v = std::getenv(name.c_str());
    if (v && *v) out += v;
    else if (dflt != std::string::npos) out += inner.substr(dflt + 2);
    else fail(n, key, "`${" + name + "}` is not set (give a default: ${" + name + ":-DIR})");
    i = close + 1;
  }
  return out;
}

Protocol Loader::parse_protocol_text(const Entry& e, const std::string& key) {
  const std::string v = lower(scalar(e, key));
  Protocol p;
  if (v == "all") p.kind = ProtocolKind::All;
  else if (v == "leave-one-demo-out" || v == "leave_one_demo_out" || v == "loo") p.kind = ProtocolKind::LeaveOneDemoOut;
  else if (v.rfind("split", 0) == 0) {
    std::string rest = v.substr(5);
    if (!rest.empty() && (rest[0] == ' ' || rest[0] == ':')) rest = rest.substr(1);
    const auto slash = rest.find('/');
    try {
      if (slash == std::string::npos) throw Error("");
      p.kind = ProtocolKind::Split;
      p.train = static_cast<int>(to_integer(rest.substr(0, slash), 1, 100000));
      p.test = static_cast<int>(to_integer(rest.substr(slash + 1), 1, 100000));
    } catch (const Error&) {
      fail(at(e), key, "'" + e.value.Scalar() + "': expected split N/M with N, M >= 1 (e.g. split 4/3)");
    }
  } else {
    fail(at(e), key, "unknown protocol '" + e.value.Scalar() + "' (all, split N/M, leave-one-demo-out)");
  }
  return p;
}

void Loader::read_settings(Experiment& ex, const Entry& e, const char* section, std::map<std::string, int>& lines) {
  const auto es = entries(e.value, e.key, setting_names(section));
  for (const auto& s : es) {
    const std::string k = e.key + "." + s.key;
    const std::string v = scalar(s, k);
    seds::TrainConfig probe;
    try {
      find_setting(s.key)->apply(probe, v);
    } catch (const Error& err) {
      fail(at(s), k, err.what());
    }
    ex.fixed[s.key] = v;
    lines[s.key] = line_of(at(s));
  }
}

std::string label_of(const std::map<std::string, std::string>& values) {
  if (values.empty()) return "default";
  std::string out;
  for (const auto& [k, v] : values) out += (out.empty() ? "" : " ") + k + "=" + v;
  return out;
}

void Loader::read_sweep(Experiment& ex, const YAML::Node* grid, const YAML::Node* list, const YAML::Node* exclude,
                        const std::map<std::string, int>& fixed_lines) {
  const auto names = setting_names();
  struct Combo {
    std::map<std::string, std::string> values;
    std::map<std::string, YAML::Node> nodes;
    int line = 0;
  };
  std::vector<Combo> combos;
  auto check_value = [&](const std::string& name, const std::string& value, const YAML::Node& n, const std::string& key) {
    seds::TrainConfig probe;
    try {
      find_setting(name)->apply(probe, value);
    } catch (const Error& err) {
      fail(n, key, err.what());
    }
    const auto fl = fixed_lines.find(name);
    if (fl != fixed_lines.end())
      fail(n, key, "`" + name + "` is also fixed in `" + find_setting(name)->info.section + ":` (line " +
                       std::to_string(fl->second) + "): give it in one place");
  };
  if (grid && list) fail(*list, "list", "give either `grid:` or `list:`, not both");
  if (grid) {
    const auto es = entries(*grid, "grid", names);
    if (es.empty()) fail(*grid, "grid", "the grid is empty");
    combos.push_back({{}, {}, line_of(*grid)});
    for (const auto& e : es) {
      const std::string k = "grid." + e.key;
      if (!e.value.IsSequence()) fail(at(e), k, "expected a list of values, got " + kind_of(e.value));
      const auto ws = words(e, k);
      std::set<std::string> seen;
      for (size_t i = 0; i < ws.size(); ++i) {
        check_value(e.key, ws[i].first, ws[i].second, k + "[" + std::to_string(i) + "]");
        if (!seen.insert(ws[i].first).second)
          fail(ws[i].second, k + "[" + std::to_string(i) + "]", "value '" + ws[i].first + "' given twice");
      }
      ex.swept.push_back(e.key);
      std::vector<Combo> next;
      for (const auto& c : combos)
        for (const auto& [w, n] : ws) {
          Combo d = c;
          d.values[e.key] = w;
          d.nodes[e.key] = n;
          next.push_back(std::move(d));
        }
      combos = std::move(next);
    }
  } else if (list) {
    if (!list->IsSequence()) fail(*list, "list", "expected a list of settings maps, got " + kind_of(*list));
    if (list->size() == 0) fail(*list, "list", "the list is empty");
    for (size_t i = 0; i < list->size(); ++i) {
      const std::string k = "list[" + std::to_string(i) + "]";
      const YAML::Node n = (*list)[i];
      if (!n.IsMap()) fail(n, k, "expected a map of settings, got " + kind_of(n));
      Combo c;
      c.line = line_of(n);
      for (const auto& e : entries(n, k, names)) {
        const std::string v = scalar(e, k + "." + e.key);
        check_value(e.key, v, at(e), k + "." + e.key);
        c.values[e.key] = v;
        c.nodes[e.key] = at(e);
        if (std::find(ex.swept.begin(), ex.swept.end(), e.key) == ex.swept.end()) ex.swept.push_back(e.key);
      }
      for (size_t j = 0; j < combos.size(); ++j)
        if (combos[j].values == c.values)
          fail(n, k, "the same settings as list[" + std::to_string(j) + "] (line " + std::to_string(combos[j].line) + ")");
      combos.push_back(std::move(c));
    }
  } else {
    combos.push_back({{}, {}, 0});
  }
  if (exclude) {
    if (!grid) fail(*exclude, "exclude", "`exclude:` removes combinations from a `grid:`; there is none");
    if (!exclude->IsSequence()) fail(*exclude, "exclude", "expected a list of partial settings maps, got " + kind_of(*exclude));
    for (size_t i = 0; i < exclude->size(); ++i) {
      const std::string k = "exclude[" + std::to_string(i) + "]";
      const YAML::Node n = (*exclude)[i];
      if (!n.IsMap()) fail(n, k, "expected a map of settings, got " + kind_of(n));
      std::map<std::string, std::string> pattern;
      for (const auto& e : entries(n, k, ex.swept)) pattern[e.key] = scalar(e, k + "." + e.key);
      if (pattern.empty()) fail(n, k, "an empty pattern would exclude every combination");
      const size_t before = combos.size();
      combos.erase(std::remove_if(combos.begin(), combos.end(),
                                  [&](const Combo& c) {
                                    for (const auto& [pk, pv] : pattern)
                                      if (c.values.at(pk) != pv) return false;
                                    return true;
                                  }),
                   combos.end());
      if (combos.size() == before) fail(n, k, "matches no combination of the grid (a misspelt value?)");
    }
    if (combos.empty()) fail(*exclude, "exclude", "every combination of the grid is excluded");
  }
  // Every combination must make a valid configuration (e.g. lbfgs handles no constraints).
  for (const auto& c : combos) {
    seds::TrainConfig probe;
    for (const auto& [k, v] : ex.fixed) find_setting(k)->apply(probe, v);
    for (const auto& [k, v] : c.values) find_setting(k)->apply(probe, v);
    try {
      check_config(probe);
    } catch (const Error& err) {
      const std::string where_key = grid ? "grid" : (list ? "list" : "train");
      const int line = c.line;
      fail(line, where_key, "the combination " + label_of(c.values) + ": " + err.what() +
                                (grid ? " (drop it with `exclude:` or use `list:`)" : ""));
    }
    Setting s;
    s.values = c.values;
    s.label = label_of(c.values);
    s.line = c.line;
    ex.settings.push_back(std::move(s));
  }
}

void Loader::read_metrics(Experiment& ex, const Entry& e) {
  std::vector<std::string> names;
  for (const auto& m : known_metrics()) names.emplace_back(m.name);
  for (const auto& [w, n] : words(e, "metrics")) {
    if (std::find(names.begin(), names.end(), w) == names.end())
      fail(n, "metrics", "unknown metric '" + w + "' (" + join(names) + ")");
    if (std::find(ex.metrics.begin(), ex.metrics.end(), w) != ex.metrics.end())
      fail(n, "metrics", "metric '" + w + "' given twice");
    ex.metrics.push_back(w);
  }
}

void Loader::read_aggregates(Experiment& ex, const Entry& e) {
  ex.aggregates.clear();
  for (const auto& [w, n] : words(e, "aggregate")) {
    const std::string l = lower(w);
    Aggregate a;
    if (l == "mean") a = Aggregate::Mean;
    else if (l == "median") a = Aggregate::Median;
    else if (l == "worst") a = Aggregate::Worst;
    else if (l == "per_motion" || l == "per-motion") a = Aggregate::PerMotion;
    else fail(n, "aggregate", "unknown aggregation '" + w + "' (mean, median, worst, per_motion)");
    if (std::find(ex.aggregates.begin(), ex.aggregates.end(), a) != ex.aggregates.end())
      fail(n, "aggregate", "'" + w + "' given twice");
    ex.aggregates.push_back(a);
  }
}

void Loader::read_run(Experiment& ex, const Entry& e) {
  for (const auto& s : entries(e.value, "run", {"threads_per_cell", "workers", "cell_timeout_s"})) {
    const std::string k = "run." + s.key;
    if (s.key == "threads_per_cell")
      ex.threads_per_cell = static_cast<int>(convert(s.value, k, [](const std::string& v) { return to_integer(v, 1, 256); }));
    else if (s.key == "workers")
      ex.workers = static_cast<int>(convert(s.value, k, [](const std::string& v) { return to_integer(v, 0, 4096); }));
    else
      ex.cell_timeout_s = convert(s.value, k, [](const std::string& v) { return to_number(v, 0.0, 1e7); });
  }
}

Experiment Loader::run(const std::string& text) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    fail(e.mark.line >= 0 ? e.mark.line + 1 : 0, "", "not valid YAML: " + e.msg);
  }
  Experiment ex;
  ex.file = file_;
  ex.name = fs::path(file_).stem().string();
  ex.metrics = {};
  ex.aggregates = {Aggregate::Mean, Aggregate::Median, Aggregate::Worst, Aggregate::PerMotion};
  if (!root.IsMap()) fail(root, "", "an experiment file is a map (name, datasets, protocol, grid, ...), got " + kind_of(root));
  const auto es = entries(root, "", {"name", "description", "datasets", "protocol", "preprocess", "train", "grid",
                                     "list", "exclude", "metrics", "aggregate", "run"});
  const YAML::Node *grid = nullptr, *list = nullptr, *exclude = nullptr, *datasets = nullptr;
  std::map<std::string, int> fixed_lines;
  bool have_protocol = false;
  for (const auto& e : es) {
    if (e.key == "name") ex.name = scalar(e, "name");
    else if (e.key == "description") ex.description = scalar(e, "description");
    else if (e.key == "datasets") datasets = &e.value;
    else if (e.key == "protocol") {
      read_protocol(ex, e);
      have_protocol = true;
    } else if (e.key == "preprocess") read_settings(ex, e, "preprocess", fixed_lines);
    else if (e.key == "train") read_settings(ex, e, "train", fixed_lines);
    else if (e.key == "grid") grid = &e.value;
    else if (e.key == "list") list = &e.value;
    else if (e.key == "exclude") exclude = &e.value;
    else if (e.key == "metrics") read_metrics(ex, e);
    else if (e.key == "aggregate") read_aggregates(ex, e);
    else if (e.key == "run") read_run(ex, e);
  }
  if (!datasets) fail(root, "datasets", "missing: at least one dataset (kind: csv, helloworld, lair, lasa or synthetic)");
  if (!datasets->IsSequence()) fail(*datasets, "datasets", "expected a list of datasets, got " + kind_of(*datasets));
  if (datasets->size() == 0) fail(*datasets, "datasets", "the list is empty");
  for (size_t i = 0; i < datasets->size(); ++i) read_dataset(ex, (*datasets)[i], "datasets[" + std::to_string(i) + "]");
  bool every_own = true;
  for (auto& d : ex.datasets) {
    if (!d.own_protocol) d.protocol = ex.protocol;
    every_own = every_own && d.own_protocol;
  }
  if (!have_protocol && !every_own) fail(root, "protocol", "missing (all, split N/M or leave-one-demo-out)");
  if (ex.metrics.empty()) ex.metrics = {"test_vrmse", "test_sea", "test_reached", "seconds"};
  read_sweep(ex, grid, list, exclude, fixed_lines);
  for (size_t d = 0; d < ex.datasets.size(); ++d) {
    const Dataset& ds = ex.datasets[d];
    if (ds.motions.empty() && (options_.check_data || ds.kind == DatasetKind::Synthetic))
      fail(ds.line, "datasets[" + std::to_string(d) + "]", "no motions (an empty folder, or no `motions:` with check_data off)");
    if (ds.protocol.kind == ProtocolKind::Split && ds.kind == DatasetKind::Synthetic &&
        ds.synthetic.n_demos < ds.protocol.train + ds.protocol.test)
      fail(ds.line, "datasets[" + std::to_string(d) + "].demos",
           std::to_string(ds.synthetic.n_demos) + " demos per motion, the protocol " + to_string(ds.protocol) +
               " needs " + std::to_string(ds.protocol.train + ds.protocol.test));
    if (ds.protocol.kind == ProtocolKind::LeaveOneDemoOut && ds.kind == DatasetKind::Synthetic && ds.synthetic.n_demos < 2)
      fail(ds.line, "datasets[" + std::to_string(d) + "].demos", "leave-one-demo-out needs at least 2 demos per motion");
    for (const auto& m : ds.motions)
      for (size_t s = 0; s < ex.settings.size(); ++s) {
        Cell c;
        c.index = static_cast<int>(ex.cells.size());
        c.dataset = static_cast<int>(d);
        c.motion = m;
        c.setting = static_cast<int>(s);
        ex.cells.push_back(std::move(c));
      }
  }
  // The key: everything that determines a cell's result, in a canonical order.
  for (Cell& c : ex.cells) {
    const Dataset& ds = ex.datasets[c.dataset];
    std::ostringstream k;
    k << "pbd-experiment-cell 1\n";
    k << "dataset.kind=" << to_string(ds.kind) << "\n";
    if (ds.kind == DatasetKind::Synthetic) {
      const auto& s = ds.synthetic;
      k.precision(17);
      k << "dataset.synthetic=dim:" << s.dim << " demos:" << s.n_demos << " points:" << s.points << " rate_hz:" << s.rate_hz
        << " noise:" << s.noise_std << " start_spread:" << s.start_spread << " length_jitter:" << s.length_jitter
        << " units_scale:" << s.units_scale << " units:" << s.units << " seed:" << s.seed << "\n";
    } else {
      k << "dataset.path=" << ds.path << "\n";
    }
    k << "dataset.defaults=" << (ds.dataset_defaults ? 1 : 0) << "\n";
    k << "motion=" << c.motion << "\n";
    k << "protocol=" << to_string(ds.protocol) << "\n";
    std::map<std::string, std::string> all = ex.fixed;
    for (const auto& [n, v] : ex.settings[c.setting].values) all[n] = v;
    for (const auto& [n, v] : all) k << "setting." << n << "=" << v << "\n";
    k << "threads_per_cell=" << ex.threads_per_cell << "\n";
    c.key = k.str();
    c.hash = fnv1a_hex(c.key);
  }
  return ex;
}

}  // namespace

// ----------------------------------------------------------------------------------------------------------

ExperimentError::ExperimentError(std::string f, int l, std::string k, const std::string& message)
    : std::runtime_error(where(f, l, k, message)), file(std::move(f)), line(l), key(std::move(k)) {}

const char* to_string(DatasetKind kind) {
  switch (kind) {
    case DatasetKind::Csv: return "csv";
    case DatasetKind::HelloWorld: return "helloworld";
    case DatasetKind::Lair: return "lair";
    case DatasetKind::Lasa: return "lasa";
    case DatasetKind::Synthetic: return "synthetic";
  }
  return "?";
}

std::string to_string(const Protocol& p) {
  switch (p.kind) {
    case ProtocolKind::All: return "all";
    case ProtocolKind::Split: return "split " + std::to_string(p.train) + "/" + std::to_string(p.test);
    case ProtocolKind::LeaveOneDemoOut: return "leave-one-demo-out";
  }
  return "?";
}

const char* to_string(Aggregate a) {
  switch (a) {
    case Aggregate::Mean: return "mean";
    case Aggregate::Median: return "median";
    case Aggregate::Worst: return "worst";
    case Aggregate::PerMotion: return "per_motion";
  }
  return "?";
}

const std::vector<MetricInfo>& known_metrics() {
  static const std::vector<MetricInfo> m = {
      {"test_vrmse", true, "velocity RMSE of the executed field on the test demos [unit/s]"},
      {"test_sea", true, "mean swept error area of the test reproductions [unit^2]"},
      {"test_dtw", true, "mean DTW distance per path length on the test demos [1]"},
      {"test_frechet", true, "mean discrete Frechet distance on the test demos [unit]"},
      {"test_final_error", true, "mean final distance to the target on the test demos [unit]"},
      {"test_direction_error", true, "pooled direction error on the test demos [1]"},
      {"test_reached", false, "fraction of test reproductions that reach the target in time [0..1]"},
      {"train_vrmse", true, "velocity RMSE on the training demos [unit/s]"},
      {"train_sea", true, "mean swept error area on the training demos [unit^2]"},
      {"train_reached", false, "fraction of training reproductions that reach the target in time [0..1]"},
      {"k_used", true, "the number of Gaussians used (mean over folds)"},
      {"seconds", true, "wall-clock training time of the cell (preprocessing + EM + SEDS, all folds) [s]"},
      {"evaluations", true, "cost evaluations of the optimiser"},
      {"stability_margin", true, "max_k lambda_max of the stability matrix (< 0: stable)"},
  };
  return m;
}

const std::vector<SettingInfo>& known_settings() {
  static const std::vector<SettingInfo> out = [] {
    std::vector<SettingInfo> v;
    for (const auto& d : setting_defs()) v.push_back(d.info);
    return v;
  }();
  return out;
}

void apply_setting(seds::TrainConfig& config, const std::string& name, const std::string& value) {
  const SettingDef* d = find_setting(name);
  if (!d) throw Error("unknown setting '" + name + "' (" + join(setting_names()) + ")");
  d->apply(config, value);
}

void check_config(const seds::TrainConfig& c) {
  const bool unconstrained = c.seds.solver == seds::Solver::NloptBobyqa || c.seds.solver == seds::Solver::NloptLbfgs;
  if (unconstrained && c.seds.stability != seds::StabilityMode::Parametrised)
    throw Error(std::string("solver ") + seds::to_string(c.seds.solver) +
                " handles no constraints: it needs stability parametrised, not " + seds::to_string(c.seds.stability));
#ifndef PBD_WITH_IPOPT
  if (c.seds.solver == seds::Solver::Ipopt) throw Error("solver ipopt: this build has no Ipopt (PBD_WITH_IPOPT off)");
#endif
  if (c.shaping.max_speed_factor > 0 && !(c.shaping.onset_factor < c.shaping.max_speed_factor))
    throw Error("speed_onset_factor (" + std::to_string(c.shaping.onset_factor) + ") must be below max_speed_factor (" +
                std::to_string(c.shaping.max_speed_factor) + ")");
  if (c.preprocess.velocity == seds::VelocityMethod::SavitzkyGolay && c.preprocess.sg_window < c.preprocess.sg_order + 2)
    throw Error("sg_window (" + std::to_string(c.preprocess.sg_window) + ") must be at least sg_order + 2 (" +
                std::to_string(c.preprocess.sg_order + 2) + ")");
}

Experiment parse_experiment(const std::string& text, const std::string& file, const LoadOptions& options) {
  return Loader(file, options).run(text);
}

Experiment load_experiment(const std::string& path, const LoadOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ExperimentError(path, 0, "", "cannot read the experiment file");
  std::ostringstream s;
  s << in.rdbuf();
  return parse_experiment(s.str(), path, options);
}

seds::TrainConfig cell_config(const Experiment& e, const Cell& cell) {
  const Dataset& ds = e.datasets.at(static_cast<size_t>(cell.dataset));
  seds::BenchOptions b;
  b.dataset = ds.kind == DatasetKind::Lair         ? seds::BenchDataset::Lair
              : ds.kind == DatasetKind::HelloWorld ? seds::BenchDataset::HelloWorld
              : ds.kind == DatasetKind::Lasa       ? seds::BenchDataset::Lasa
                                                   : seds::BenchDataset::Csv;
  if (ds.dataset_defaults) b = seds::with_dataset_defaults(b);
  seds::TrainConfig c = b.train;
  for (const auto& [k, v] : e.fixed) apply_setting(c, k, v);
  for (const auto& [k, v] : e.settings.at(static_cast<size_t>(cell.setting)).values) apply_setting(c, k, v);
  c.threads = e.threads_per_cell;
  return c;
}

seds::DemoSet load_motion(const Dataset& d, const std::string& motion) {
  if (d.kind == DatasetKind::Synthetic) {
    seds::SyntheticOptions o = d.synthetic;
    o.shape = seds::parse_synthetic_shape(motion);
    seds::DemoSet s = seds::make_synthetic_demos(o);
    s.name = motion;
    return s;
  }
  const std::string ext = d.kind == DatasetKind::Lasa ? ".mat" : ".csv";
  seds::DemoSet s = seds::load_demos({(fs::path(d.path) / (motion + ext)).string()});
  if (d.kind == DatasetKind::HelloWorld) s.units = "cm";  // as pbd bench gives them
  else if (d.kind == DatasetKind::Lair) s.units = "px";
  else if (d.kind == DatasetKind::Lasa) s.units = "mm";
  return s;
}

std::string fnv1a_hex(const std::string& bytes) {
  std::uint64_t h = 14695981039346656037ULL;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string describe(const Experiment& e) {
  std::ostringstream o;
  o << "experiment " << e.name << ": ";
  for (size_t i = 0; i < e.datasets.size(); ++i) {
    const auto& d = e.datasets[i];
    o << (i ? "; " : "") << d.name << " (" << to_string(d.kind) << ", " << d.motions.size() << " motions)";
  }
  o << "; protocol " << to_string(e.protocol);
  for (const auto& d : e.datasets)
    if (to_string(d.protocol) != to_string(e.protocol)) o << " (" << d.name << ": " << to_string(d.protocol) << ")";
  o << "; ";
  if (e.swept.empty()) o << "no swept settings";
  else o << "swept: " << join(e.swept);
  o << "; " << e.settings.size() << " settings, " << e.cells.size() << " cells";
  return o.str();
}

}  // namespace pbd::experiment
