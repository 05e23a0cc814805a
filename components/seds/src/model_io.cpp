// YAML model files. See model_io.hpp.
#include "pbd/seds/model_io.hpp"

#include "pbd/seds/ds.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace pbd::seds {
namespace {

std::string dstr(double v) {
  if (std::isnan(v)) return ".nan";
  if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

void emit_vec(YAML::Emitter& e, const Eigen::VectorXd& v) {
  e << YAML::Flow << YAML::BeginSeq;
  for (Eigen::Index i = 0; i < v.size(); ++i) e << dstr(v(i));
  e << YAML::EndSeq;
}

void emit_mat(YAML::Emitter& e, const Eigen::MatrixXd& m) {
  e << YAML::BeginSeq;
  for (Eigen::Index r = 0; r < m.rows(); ++r) emit_vec(e, m.row(r).transpose());
  e << YAML::EndSeq;
}

struct Ctx {
  std::string src;
  [[noreturn]] void fail(const YAML::Node& n, const std::string& key, const std::string& msg) const {
    std::ostringstream os;
    os << src;
    if (n.IsDefined() && n.Mark().line >= 0) os << ":" << n.Mark().line + 1;
    os << ": key '" << key << "': " << msg;
    throw Error(os.str());
  }
  YAML::Node req(const YAML::Node& parent, const char* key, const std::string& path) const {
    const YAML::Node n = parent[key];
    if (!n.IsDefined() || n.IsNull()) fail(parent, path.empty() ? key : path + "." + key, "missing");
    return n;
  }
  double num(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(n, key, "expected a number");
    const std::string s = n.Scalar();
    if (s == ".nan" || s == ".NaN" || s == ".NAN") return std::nan("");
    if (s == ".inf" || s == "+.inf" || s == ".Inf") return HUGE_VAL;
    if (s == "-.inf" || s == "-.Inf") return -HUGE_VAL;
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0') fail(n, key, "'" + s + "' is not a number");
    return v;
  }
  std::string str(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(n, key, "expected a string");
    return n.Scalar();
  }
  long integer(const YAML::Node& n, const std::string& key) const {
    const double v = num(n, key);
    if (v != std::floor(v) || std::abs(v) > 9e15) fail(n, key, "expected an integer");
    return static_cast<long>(v);
  }
  Eigen::VectorXd vec(const YAML::Node& n, const std::string& key, Eigen::Index size) const {
    if (!n.IsSequence()) fail(n, key, "expected a list of numbers");
    if (size >= 0 && static_cast<Eigen::Index>(n.size()) != size)
      fail(n, key, "has " + std::to_string(n.size()) + " entries, expected " + std::to_string(size));
    Eigen::VectorXd v(n.size());
    for (size_t i = 0; i < n.size(); ++i) v(static_cast<Eigen::Index>(i)) = num(n[i], key + "[" + std::to_string(i) + "]");
    return v;
  }
  Eigen::MatrixXd mat(const YAML::Node& n, const std::string& key, int d) const {
    if (!n.IsSequence() || static_cast<int>(n.size()) != d) fail(n, key, "expected " + std::to_string(d) + " rows");
    Eigen::MatrixXd m(d, d);
    for (int r = 0; r < d; ++r) m.row(r) = vec(n[r], key + "[" + std::to_string(r) + "]", d).transpose();
    return m;
  }
};

}  // namespace

std::string to_string(Objective o) { return o == Objective::Mse ? "mse" : "likelihood"; }
std::string to_string(StabilityMode s) {
  switch (s) {
    case StabilityMode::Constraint: return "constraint";
    case StabilityMode::Parametrised: return "parametrised";
    case StabilityMode::Lyapunov: return "lyapunov";
  }
  return "constraint";
}
Objective parse_objective(const std::string& s) {
  if (s == "likelihood") return Objective::Likelihood;
  if (s == "mse") return Objective::Mse;
  throw Error("unknown objective '" + s + "' (likelihood, mse)");
}
StabilityMode parse_stability_mode(const std::string& s) {
  if (s == "constraint") return StabilityMode::Constraint;
  if (s == "parametrised" || s == "parametrized") return StabilityMode::Parametrised;
  if (s == "lyapunov") return StabilityMode::Lyapunov;
  throw Error("unknown stability mode '" + s + "' (constraint, parametrised, lyapunov)");
}

namespace {

std::string margin_text(const DsModel& m, int k, double lam) {
  std::ostringstream os;
  os.precision(6);
  os << "the model is not stable: λmax(" << (uses_lyapunov_matrix(m) ? "A_kᵀP + P A_k" : "A_k + A_kᵀ") << ") of component "
     << k << " is " << lam << ", it must be < 0";
  return os.str();
}

}  // namespace

std::string format_model(const ModelFile& f) {
  const DsModel& m = f.model;
  validate(m);
  int worst = -1;
  const double margin = stability_margin(m, &worst);
  if (!(margin < 0)) throw Error("format_model: " + margin_text(m, worst, margin));
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "format" << YAML::Value << "pbdds-ds-model";
  e << YAML::Key << "version" << YAML::Value << kModelFileVersion;
  e << YAML::Key << "name" << YAML::Value << m.name;
  e << YAML::Key << "d" << YAML::Value << m.d;
  e << YAML::Key << "k" << YAML::Value << m.k();
  e << YAML::Key << "units" << YAML::Value << m.units;
  e << YAML::Key << "frame" << YAML::Value << m.frame;
  e << YAML::Key << "scale" << YAML::Value << dstr(m.scale);
  e << YAML::Key << "target" << YAML::Value;
  emit_vec(e, m.target);
  e << YAML::Key << "objective" << YAML::Value << to_string(m.objective);
  e << YAML::Key << "stability" << YAML::Value << to_string(m.stability);
  e << YAML::Key << "solver" << YAML::Value << m.solver;
  e << YAML::Key << "stability_margin" << YAML::Value << dstr(margin);  // recomputed, never copied
  e << YAML::Key << "priors" << YAML::Value;
  emit_vec(e, m.priors);
  e << YAML::Key << "components" << YAML::Value << YAML::BeginSeq;
  for (int k = 0; k < m.k(); ++k) {
    e << YAML::BeginMap;
    e << YAML::Key << "mu" << YAML::Value;
    emit_vec(e, m.mu.col(k));
    e << YAML::Key << "sigma" << YAML::Value;
    emit_mat(e, m.sigma[k]);
    e << YAML::Key << "A" << YAML::Value;
    emit_mat(e, m.A[k]);
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
  e << YAML::Key << "P" << YAML::Value;
  emit_mat(e, m.P.size() ? m.P : Eigen::MatrixXd::Identity(m.d, m.d));
  e << YAML::Key << "shaping" << YAML::Value << YAML::BeginMap;  // version 2
  e << YAML::Key << "min_rate" << YAML::Value << dstr(m.shaping.min_rate);
  e << YAML::Key << "rate_radius" << YAML::Value << dstr(m.shaping.rate_radius);
  e << YAML::Key << "max_speed" << YAML::Value << dstr(m.shaping.max_speed);
  e << YAML::Key << "speed_onset" << YAML::Value << dstr(m.shaping.speed_onset);
  e << YAML::Key << "approach_rate" << YAML::Value << dstr(m.shaping.approach_rate);
  e << YAML::EndMap;
  const TrainingInfo& t = f.training;
  e << YAML::Key << "training" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "k" << YAML::Value << t.k;
  e << YAML::Key << "seed" << YAML::Value << std::to_string(t.seed);
  e << YAML::Key << "objective" << YAML::Value << t.objective;
  e << YAML::Key << "stability" << YAML::Value << t.stability;
  e << YAML::Key << "solver" << YAML::Value << t.solver;
  e << YAML::Key << "preprocessing" << YAML::Value << YAML::DoubleQuoted << t.preprocessing;
  e << YAML::Key << "options" << YAML::Value << YAML::BeginMap;
  for (const auto& [k, v] : t.options) e << YAML::Key << k << YAML::Value << YAML::DoubleQuoted << v;
  e << YAML::EndMap << YAML::EndMap;
  e << YAML::Key << "metrics" << YAML::Value << YAML::BeginMap;
  for (const auto& [k, v] : f.metrics) e << YAML::Key << k << YAML::Value << dstr(v);
  e << YAML::EndMap;
  e << YAML::EndMap;
  if (!e.good()) throw Error("format_model: YAML emitter error: " + e.GetLastError());
  return std::string("# pbdds learned dynamical system (see pbd/seds/model_io.hpp)\n") + e.c_str() + "\n";
}

ModelFile parse_model(const std::string& text, const std::string& src) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& ex) {
    throw Error(src + ":" + std::to_string(ex.mark.line + 1) + ": YAML syntax error: " + ex.msg);
  }
  const Ctx c{src};
  if (!root.IsMap()) throw Error(src + ": not a YAML mapping (expected a pbdds-ds-model file)");
  const YAML::Node fmt = c.req(root, "format", "");
  if (c.str(fmt, "format") != "pbdds-ds-model") c.fail(fmt, "format", "'" + fmt.Scalar() + "' is not pbdds-ds-model");
  const YAML::Node ver = c.req(root, "version", "");
  const long version = c.integer(ver, "version");
  if (version < 1 || version > kModelFileVersion)
    c.fail(ver, "version", "unsupported version " + ver.Scalar() + " (this build reads 1.." + std::to_string(kModelFileVersion) + ")");
  ModelFile f;
  DsModel& m = f.model;
  if (root["name"]) m.name = c.str(root["name"], "name");
  const YAML::Node dn = c.req(root, "d", "");
  m.d = static_cast<int>(c.integer(dn, "d"));
  if (m.d < 1 || m.d > kMaxDim) c.fail(dn, "d", "must be 1..7");
  const YAML::Node kn = c.req(root, "k", "");
  const long K = c.integer(kn, "k");
  if (K < 1 || K > 10000) c.fail(kn, "k", "must be >= 1");
  if (root["units"]) m.units = c.str(root["units"], "units");
  if (root["frame"]) m.frame = c.str(root["frame"], "frame");
  m.scale = c.num(c.req(root, "scale", ""), "scale");
  if (!(m.scale > 0)) c.fail(root["scale"], "scale", "must be > 0");
  m.target = c.vec(c.req(root, "target", ""), "target", m.d);
  try {
    if (root["objective"]) m.objective = parse_objective(c.str(root["objective"], "objective"));
  } catch (const Error& e) {
    c.fail(root["objective"], "objective", e.what());
  }
  try {
    if (root["stability"]) m.stability = parse_stability_mode(c.str(root["stability"], "stability"));
  } catch (const Error& e) {
    c.fail(root["stability"], "stability", e.what());
  }
  if (root["solver"]) m.solver = root["solver"].IsNull() ? "" : c.str(root["solver"], "solver");
  if (root["stability_margin"]) m.stability_margin = c.num(root["stability_margin"], "stability_margin");
  m.priors = c.vec(c.req(root, "priors", ""), "priors", K);
  const YAML::Node comps = c.req(root, "components", "");
  if (!comps.IsSequence() || static_cast<long>(comps.size()) != K)
    c.fail(comps, "components", "expected a list of " + std::to_string(K) + " components");
  m.mu.resize(m.d, K);
  for (long k = 0; k < K; ++k) {
    const std::string p = "components[" + std::to_string(k) + "]";
    const YAML::Node ck = comps[k];
    if (!ck.IsMap()) c.fail(ck, p, "expected a mapping with mu, sigma, A");
    m.mu.col(k) = c.vec(c.req(ck, "mu", p), p + ".mu", m.d);
    m.sigma.push_back(c.mat(c.req(ck, "sigma", p), p + ".sigma", m.d));
    m.A.push_back(c.mat(c.req(ck, "A", p), p + ".A", m.d));
    Eigen::LLT<Eigen::MatrixXd> llt(m.sigma.back());
    if (llt.info() != Eigen::Success) c.fail(ck["sigma"], p + ".sigma", "is not positive definite");
  }
  if (root["P"]) m.P = c.mat(root["P"], "P", m.d);
  else m.P = Eigen::MatrixXd::Identity(m.d, m.d);
  if (const YAML::Node sh = root["shaping"]) {
    if (version < 2) c.fail(sh, "shaping", "is a version-2 key, the file says version " + std::to_string(version));
    if (!sh.IsMap()) c.fail(sh, "shaping", "expected a mapping with min_rate, rate_radius, max_speed, speed_onset, approach_rate");
    for (const auto& kv : sh) {
      const std::string key = kv.first.Scalar();
      double* dst = key == "min_rate" ? &m.shaping.min_rate : key == "rate_radius" ? &m.shaping.rate_radius
                    : key == "max_speed" ? &m.shaping.max_speed : key == "speed_onset" ? &m.shaping.speed_onset
                    : key == "approach_rate" ? &m.shaping.approach_rate : nullptr;
      if (!dst)
        c.fail(kv.first, "shaping." + key, "unknown key (min_rate, rate_radius, max_speed, speed_onset, approach_rate)");
      *dst = c.num(kv.second, "shaping." + key);
    }
    const std::string bad = check_shaping(m.shaping);
    if (!bad.empty()) c.fail(sh, "shaping", bad);
  }
  if (const YAML::Node t = root["training"]) {
    if (!t.IsMap()) c.fail(t, "training", "expected a mapping");
    TrainingInfo& ti = f.training;
    if (t["k"]) ti.k = static_cast<int>(c.integer(t["k"], "training.k"));
    if (t["seed"]) {
      const std::string s = c.str(t["seed"], "training.seed");
      char* end = nullptr;
      ti.seed = std::strtoull(s.c_str(), &end, 10);
      if (s.empty() || *end != '\0') c.fail(t["seed"], "training.seed", "'" + s + "' is not an unsigned integer");
    }
    auto s = [&](const char* key, std::string& out) {
      if (t[key] && !t[key].IsNull()) out = c.str(t[key], std::string("training.") + key);
    };
    s("objective", ti.objective);
    s("stability", ti.stability);
    s("solver", ti.solver);
    s("preprocessing", ti.preprocessing);
    if (const YAML::Node o = t["options"]) {
      if (!o.IsMap()) c.fail(o, "training.options", "expected a mapping");
      for (const auto& kv : o) {
        const std::string key = kv.first.Scalar();
        ti.options[key] = kv.second.IsNull() ? "" : c.str(kv.second, "training.options." + key);
      }
    }
  }
  if (const YAML::Node mt = root["metrics"]) {
    if (!mt.IsMap()) c.fail(mt, "metrics", "expected a mapping");
    for (const auto& kv : mt) {
      const std::string key = kv.first.Scalar();
      f.metrics[key] = c.num(kv.second, "metrics." + key);
    }
  }
  try {
    validate(m);
  } catch (const Error& e) {
    throw Error(src + ": " + e.what());
  }
  // Never trust the stored margin: a hand-edited or corrupt file must not load as a "stable" model.
  int worst = -1;
  const double margin = stability_margin(m, &worst);
  if (!(margin < 0)) {
    const std::string key = "components[" + std::to_string(worst) + "].A";
    c.fail(worst >= 0 ? comps[worst]["A"] : root, key, margin_text(m, worst, margin) + " (stored stability_margin: " +
                                                       (root["stability_margin"] ? root["stability_margin"].Scalar() : "none") + ")");
  }
  m.stability_margin = margin;
  return f;
}

void save_model(const std::string& path, const ModelFile& f) {
  const std::string text = format_model(f);
  std::ofstream out(path, std::ios::binary);
  if (!out) throw Error(path + ": cannot write the model file");
  out << text;
  if (!out) throw Error(path + ": write failed");
}

ModelFile load_model(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the model file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_model(ss.str(), path);
}

}  // namespace pbd::seds
