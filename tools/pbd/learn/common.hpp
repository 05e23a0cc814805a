// Shared pieces of the learning subcommands: SEDS option parsing, the live progress line, model files.
#pragma once

#include "args.hpp"

#include "pbd/seds/bench.hpp"
#include "pbd/seds/seds.hpp"
#include "pbd/seds/types.hpp"

#include <chrono>
#include <cstdio>
#include <string>

namespace pbd::cli::learn {

/// Options common to `train` and `bench` (all take a value).
inline const std::set<std::string>& training_option_names() {
  static const std::set<std::string> s{"--solver", "--objective", "--stability", "--k", "--k-max", "--seed",
                                       "--max-iter", "--restarts", "--resample", "--target", "--time-limit"};
  return s;
}

/// Solver from the CLI name: ipopt, cobyla, bobyqa, slsqp, auglag, mma, ccsaq, lbfgs, auto (or the library
/// spelling nlopt:slsqp, ...).
inline seds::Solver parse_solver(const std::string& s) {
  if (s == "auto") return seds::Solver::Auto;
  if (s == "ipopt") return seds::Solver::Ipopt;
  if (s == "cobyla") return seds::Solver::NloptCobyla;
  if (s == "bobyqa") return seds::Solver::NloptBobyqa;
  if (s == "slsqp") return seds::Solver::NloptSlsqp;
  if (s == "auglag") return seds::Solver::NloptAuglagLbfgs;
  if (s == "mma") return seds::Solver::NloptMma;
  if (s == "ccsaq") return seds::Solver::NloptCcsaq;
  if (s == "lbfgs") return seds::Solver::NloptLbfgs;
  try {
    return seds::solver_from_string(s);
  } catch (const seds::Error&) {
    throw UsageError("--solver: unknown solver '" + s + "' (ipopt, cobyla, bobyqa, slsqp, auglag, mma, ccsaq, lbfgs, auto)");
  }
}

/// Fills a TrainConfig from the parsed options (UsageError on bad values). Returns a note for the user when a
/// default was adapted (e.g. bobyqa/lbfgs need the parametrised model), else "".
inline std::string training_config(const ParsedArgs& a, seds::TrainConfig& c) {
  std::string note;
  const std::string obj = a.get("--objective", "likelihood");
  if (obj == "likelihood") c.seds.objective = seds::Objective::Likelihood;
  else if (obj == "mse") c.seds.objective = seds::Objective::Mse;
  else throw UsageError("--objective: '" + obj + "' (likelihood or mse)");
  c.seds.solver = parse_solver(a.get("--solver", "auto"));
  const bool unconstrained = c.seds.solver == seds::Solver::NloptBobyqa || c.seds.solver == seds::Solver::NloptLbfgs;
  const std::string st = a.get("--stability", unconstrained ? "parametrised" : "constraint");
  if (st == "constraint") c.seds.stability = seds::StabilityMode::Constraint;
  else if (st == "parametrised" || st == "parameterised") c.seds.stability = seds::StabilityMode::Parametrised;
  else if (st == "lyapunov") c.seds.stability = seds::StabilityMode::Lyapunov;
  else throw UsageError("--stability: '" + st + "' (constraint, parametrised or lyapunov)");
  if (unconstrained && !a.has("--stability")) {
    note = std::string(seds::to_string(c.seds.solver)) + " handles no nonlinear constraints: using --stability parametrised";
  }
  const std::string k = a.get("--k", "auto");
  c.k = k == "auto" ? 0 : static_cast<int>(ParsedArgs::to_int("--k", k, 1, 50));
  c.k_max = static_cast<int>(a.get_int("--k-max", 8, 1, 50));
  c.seed = static_cast<unsigned>(a.get_int("--seed", 1, 0, 4294967295L));
  c.seds.max_iterations = static_cast<int>(a.get_int("--max-iter", c.seds.max_iterations, 1, 100000000));
  c.seds.restarts = static_cast<int>(a.get_int("--restarts", 0, 0, 1000));
  c.resample = static_cast<int>(a.get_int("--resample", 0, 0, 1000000));
  if (c.resample != 0 && c.resample < 3) throw UsageError("--resample: " + std::to_string(c.resample) + " (0 or at least 3)");
  if (a.has("--time-limit")) c.seds.time_limit_s = static_cast<double>(a.get_int("--time-limit", 0, 0, 1000000));
  if (a.has("--target")) {
    const auto v = ParsedArgs::to_doubles("--target", a.get("--target"));
    c.target = Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
  }
  return note;
}

/// Live progress on stderr: one line rewritten with '\r' on a terminal, a line every `period` seconds otherwise.
class ProgressPrinter {
public:
  explicit ProgressPrinter(bool quiet = false);
  ~ProgressPrinter() { finish(); }
  /// The callback for train_seds (never cancels).
  seds::ProgressCallback callback();
  /// Ends the updating line (newline on a terminal). Idempotent.
  void finish();
  /// A prefix for the line (e.g. the motion name in `bench`).
  void set_prefix(const std::string& p) { prefix_ = p; }

private:
  void print(const seds::SedsProgress& p, bool force);
  bool tty_ = false, quiet_ = false, open_ = false;
  double last_ = -1e9;
  std::string prefix_;
  seds::SedsProgress latest_;
};

/// Model files (YAML). Uses the library's model_io when it provides one, else the CLI's own format.
void save_model_file(const seds::DsModel& m, const std::string& path, const std::string& extra_yaml_comment = "");
seds::DsModel load_model_file(const std::string& path);

/// "1.23 s", "850 ms"
std::string seconds_text(double s);

}  // namespace pbd::cli::learn
