// Shared pieces of the learning subcommands (see common.hpp).
#include "common.hpp"

#include "pbd/seds/ds.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <unistd.h>

namespace pbd::cli::learn {

ProgressPrinter::ProgressPrinter(bool quiet) : tty_(::isatty(2) != 0), quiet_(quiet) {}

seds::ProgressCallback ProgressPrinter::callback() {
  return [this](const seds::SedsProgress& p) {
    latest_ = p;
    print(p, false);
    return true;
  };
}

void ProgressPrinter::print(const seds::SedsProgress& p, bool force) {
  if (quiet_) return;
  const double period = tty_ ? 0.1 : 2.0;
  if (!force && p.elapsed_s - last_ < period) return;
  last_ = p.elapsed_s;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%srun %d  iter %6d  evals %7d  cost % .6e  best feasible % .6e  max violation %.2e  %7.2f s",
                prefix_.c_str(), p.run, p.iteration, p.evaluations, p.cost, p.best_feasible_cost, p.max_violation, p.elapsed_s);
  if (tty_) {
    std::cerr << "\r" << buf << "\x1b[K" << std::flush;
    open_ = true;
  } else {
    std::cerr << buf << "\n" << std::flush;
  }
}

void ProgressPrinter::finish() {
  if (!quiet_ && !tty_ && last_ > -1e8 && latest_.elapsed_s > last_) print(latest_, true);
  if (open_) {
    std::cerr << "\n" << std::flush;
    open_ = false;
  }
  last_ = -1e9;
}

std::string seconds_text(double s) {
  std::ostringstream o;
  o << std::setprecision(3);
  if (s < 1.0) o << s * 1000 << " ms";
  else o << s << " s";
  return o.str();
}

// ----------------------------------------------------------------------------------------------------------
// Model files: the CLI's own YAML layout (the library has no model file API yet).

namespace {

const char* objective_name(seds::Objective o) { return o == seds::Objective::Mse ? "mse" : "likelihood"; }
const char* stability_name(seds::StabilityMode s) {
  return s == seds::StabilityMode::Parametrised ? "parametrised" : s == seds::StabilityMode::Lyapunov ? "lyapunov" : "constraint";
}

void emit_vector(YAML::Emitter& e, const Eigen::VectorXd& v) {
  e << YAML::Flow << YAML::BeginSeq;
  for (Eigen::Index i = 0; i < v.size(); ++i) e << v(i);
  e << YAML::EndSeq;
}
void emit_matrix(YAML::Emitter& e, const Eigen::MatrixXd& m) {  // list of rows
  e << YAML::BeginSeq;
  for (Eigen::Index r = 0; r < m.rows(); ++r) emit_vector(e, m.row(r).transpose());
  e << YAML::EndSeq;
}

std::string where(const std::string& path, const YAML::Node& n, const std::string& key) {
  const auto m = n.Mark();
  return path + (m.line >= 0 ? " line " + std::to_string(m.line + 1) : "") + ", key '" + key + "'";
}

Eigen::VectorXd read_vector(const std::string& path, const YAML::Node& n, const std::string& key, Eigen::Index size) {
  if (!n || !n.IsSequence()) throw seds::Error(where(path, n, key) + ": expected a list of numbers");
  if (size >= 0 && static_cast<Eigen::Index>(n.size()) != size) {
    throw seds::Error(where(path, n, key) + ": " + std::to_string(n.size()) + " values, expected " + std::to_string(size));
  }
  Eigen::VectorXd v(static_cast<Eigen::Index>(n.size()));
  for (std::size_t i = 0; i < n.size(); ++i) {
    try {
      v(static_cast<Eigen::Index>(i)) = n[i].as<double>();
    } catch (const YAML::Exception&) {
      throw seds::Error(where(path, n[i], key) + ": element " + std::to_string(i) + " is not a number");
    }
  }
  return v;
}
Eigen::MatrixXd read_matrix(const std::string& path, const YAML::Node& n, const std::string& key, int rows, int cols) {
  if (!n || !n.IsSequence() || static_cast<int>(n.size()) != rows) {
    throw seds::Error(where(path, n, key) + ": expected " + std::to_string(rows) + " rows of " + std::to_string(cols) + " numbers");
  }
  Eigen::MatrixXd m(rows, cols);
  for (int r = 0; r < rows; ++r) m.row(r) = read_vector(path, n[static_cast<std::size_t>(r)], key, cols).transpose();
  return m;
}

}  // namespace

void save_model_file(const seds::DsModel& m, const std::string& path, const std::string& comment) {
  YAML::Emitter e;
  e.SetDoublePrecision(17);
  e << YAML::Comment("pbd SEDS model: f(x) = scale * sum_k h_k(xn) A_k xn, xn = (x - target) / scale" +
                     (comment.empty() ? std::string() : "\n" + comment));
  e << YAML::BeginMap;
  e << YAML::Key << "format" << YAML::Value << "pbd-seds-model";
  e << YAML::Key << "version" << YAML::Value << 1;
  e << YAML::Key << "name" << YAML::Value << m.name;
  e << YAML::Key << "d" << YAML::Value << m.d;
  e << YAML::Key << "k" << YAML::Value << m.k();
  e << YAML::Key << "units" << YAML::Value << m.units;
  e << YAML::Key << "frame" << YAML::Value << m.frame;
  e << YAML::Key << "objective" << YAML::Value << objective_name(m.objective);
  e << YAML::Key << "stability" << YAML::Value << stability_name(m.stability);
  e << YAML::Key << "solver" << YAML::Value << m.solver;
  e << YAML::Key << "stability_margin" << YAML::Value << m.stability_margin;
  e << YAML::Key << "scale" << YAML::Value << m.scale;
  e << YAML::Key << "target" << YAML::Value;
  emit_vector(e, m.target);
  e << YAML::Key << "priors" << YAML::Value;
  emit_vector(e, m.priors);
  e << YAML::Key << "mu" << YAML::Value << YAML::BeginSeq;
  for (int k = 0; k < m.k(); ++k) emit_vector(e, m.mu.col(k));
  e << YAML::EndSeq;
  e << YAML::Key << "sigma" << YAML::Value << YAML::BeginSeq;
  for (const auto& s : m.sigma) emit_matrix(e, s);
  e << YAML::EndSeq;
  e << YAML::Key << "A" << YAML::Value << YAML::BeginSeq;
  for (const auto& a : m.A) emit_matrix(e, a);
  e << YAML::EndSeq;
  e << YAML::Key << "P" << YAML::Value;
  emit_matrix(e, m.P.size() ? m.P : Eigen::MatrixXd::Identity(m.d, m.d));
  e << YAML::EndMap;
  std::ofstream f(path);
  if (!f) throw seds::Error(path + ": cannot write the model file");
  f << e.c_str() << "\n";
  if (!f) throw seds::Error(path + ": error while writing the model file");
}

seds::DsModel load_model_file(const std::string& path) {
  YAML::Node y;
  try {
    y = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw seds::Error(path + ": cannot open the model file");
  } catch (const YAML::Exception& e) {
    throw seds::Error(path + " line " + std::to_string(e.mark.line + 1) + ": not valid YAML (" + e.msg + ")");
  }
  if (!y.IsMap() || !y["format"] || y["format"].as<std::string>("") != "pbd-seds-model") {
    throw seds::Error(path + ": not a pbd SEDS model file (key 'format: pbd-seds-model' missing)");
  }
  const auto get_int = [&](const char* key) {
    try {
      return y[key].as<int>();
    } catch (const YAML::Exception&) {
      throw seds::Error(where(path, y[key], key) + ": missing or not an integer");
    }
  };
  seds::DsModel m;
  m.d = get_int("d");
  const int K = get_int("k");
  if (m.d < 1 || m.d > 7) throw seds::Error(where(path, y["d"], "d") + ": " + std::to_string(m.d) + " (1..7)");
  if (K < 1) throw seds::Error(where(path, y["k"], "k") + ": " + std::to_string(K) + " (need >= 1)");
  m.name = y["name"].as<std::string>("");
  m.units = y["units"].as<std::string>("m");
  m.frame = y["frame"].as<std::string>("base");
  m.solver = y["solver"].as<std::string>("");
  const std::string obj = y["objective"].as<std::string>("likelihood");
  m.objective = obj == "mse" ? seds::Objective::Mse : seds::Objective::Likelihood;
  const std::string st = y["stability"].as<std::string>("constraint");
  m.stability = st == "parametrised" ? seds::StabilityMode::Parametrised
                : st == "lyapunov"   ? seds::StabilityMode::Lyapunov
                                     : seds::StabilityMode::Constraint;
  try {
    m.scale = y["scale"].as<double>();
  } catch (const YAML::Exception&) {
    throw seds::Error(where(path, y["scale"], "scale") + ": missing or not a number");
  }
  m.target = read_vector(path, y["target"], "target", m.d);
  m.priors = read_vector(path, y["priors"], "priors", K);
  m.mu.resize(m.d, K);
  const YAML::Node mu = y["mu"], sg = y["sigma"], A = y["A"];
  for (const auto& [node, key] : {std::pair<YAML::Node, const char*>{mu, "mu"}, {sg, "sigma"}, {A, "A"}}) {
    if (!node || !node.IsSequence() || static_cast<int>(node.size()) != K) {
      throw seds::Error(where(path, node, key) + ": expected " + std::to_string(K) + " entries (one per Gaussian)");
    }
  }
  for (int k = 0; k < K; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    m.mu.col(k) = read_vector(path, mu[kk], "mu", m.d);
    m.sigma.push_back(read_matrix(path, sg[kk], "sigma", m.d, m.d));
    m.A.push_back(read_matrix(path, A[kk], "A", m.d, m.d));
  }
  m.P = y["P"] ? read_matrix(path, y["P"], "P", m.d, m.d) : Eigen::MatrixXd::Identity(m.d, m.d);
  try {
    seds::validate(m);
  } catch (const seds::Error& e) {
    throw seds::Error(path + ": " + e.what());
  }
  m.stability_margin = seds::stability_margin(m);
  return m;
}

}  // namespace pbd::cli::learn
