// Shared pieces of the learning subcommands (see common.hpp).
#include "common.hpp"

#include "pbd/seds/preprocess.hpp"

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

int print_help(const Command& c) {
  std::cout << "pbd " << c.name << " — " << c.summary << "\nusage:\n" << c.usage << "\n";
  return 0;
}

std::string seconds_text(double s) {
  std::ostringstream o;
  o << std::setprecision(3);
  if (s < 1.0) o << s * 1000 << " ms";
  else o << s << " s";
  return o.str();
}

// ----------------------------------------------------------------------------------------------------------
// Option parsing

seds::Solver parse_solver(const std::string& s) {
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

namespace {

double one_number(const ParsedArgs& a, const char* name, double lo, double hi) {
  const auto v = ParsedArgs::to_doubles(name, a.get(name));
  if (v.size() != 1) throw UsageError(std::string(name) + " takes one number");
  if (!(v[0] >= lo && v[0] <= hi)) {
    std::ostringstream o;
    o << name << ": " << a.get(name) << " is out of range [" << lo << ", " << hi << "]";
    throw UsageError(o.str());
  }
  return v[0];
}

seds::ResampleMode resample_mode(const std::string& s) {
  if (s == "time") return seds::ResampleMode::Time;
  if (s == "arclength" || s == "arc-length" || s == "arc") return seds::ResampleMode::ArcLength;
  throw UsageError("--resample: mode '" + s + "' (time or arclength)");
}

void preprocessing_config(const ParsedArgs& a, seds::PreprocessOptions& p) {
  if (a.has("--velocity")) {
    const std::string v = a.get("--velocity");
    if (v == "fd" || v == "forward") p.velocity = seds::VelocityMethod::ForwardDifference;
    else if (v == "sg" || v == "savitzky-golay") p.velocity = seds::VelocityMethod::SavitzkyGolay;
    else if (v == "recorded" || v == "file") p.velocity = seds::VelocityMethod::Recorded;
    else throw UsageError("--velocity: '" + v + "' (fd, sg or recorded)");
  }
  if (a.has("--sg-order")) p.sg_order = static_cast<int>(a.get_int("--sg-order", p.sg_order, 1, 6));
  if (a.has("--sg-window")) {
    p.sg_window = static_cast<int>(a.get_int("--sg-window", p.sg_window, 3, 100001));
    if (p.sg_window % 2 == 0 || p.sg_window < p.sg_order + 2) {
      throw UsageError("--sg-window: " + std::to_string(p.sg_window) + " (odd and >= --sg-order + 2 = " +
                       std::to_string(p.sg_order + 2) + ")");
    }
  }
  if ((a.has("--sg-window") || a.has("--sg-order") || a.has("--sg-smooth")) && a.has("--velocity") &&
      p.velocity != seds::VelocityMethod::SavitzkyGolay) {
    throw UsageError("--sg-window/--sg-order/--sg-smooth need --velocity sg");
  }
  if (a.has("--sg-window") || a.has("--sg-order") || a.has("--sg-smooth")) p.velocity = seds::VelocityMethod::SavitzkyGolay;
  if (a.has("--sg-smooth")) p.sg_smooth_positions = true;
  if (a.has("--trim")) p.trim_speed = one_number(a, "--trim", 0.0, 0.99);
  if (a.has("--resample")) {
    std::string v = a.get("--resample");
    const auto sep = v.find_first_of(":,");
    p.resample = seds::ResampleMode::Time;
    if (sep != std::string::npos) {
      p.resample = resample_mode(v.substr(sep + 1));
      v = v.substr(0, sep);
    }
    p.resample_points = static_cast<int>(ParsedArgs::to_int("--resample", v, 0, 10000000));
    if (p.resample_points == 0) p.resample = seds::ResampleMode::None;
    else if (p.resample_points < 3) throw UsageError("--resample: " + v + " (0 or at least 3 points)");
  }
  if (a.has("--resample-mode")) {
    if (!a.has("--resample")) throw UsageError("--resample-mode needs --resample N");
    if (p.resample != seds::ResampleMode::None) p.resample = resample_mode(a.get("--resample-mode"));
  }
  if (a.has("--target")) {
    const auto v = ParsedArgs::to_doubles("--target", a.get("--target"));
    p.target = Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
  }
  if (a.has("--scale")) {
    const std::string v = a.get("--scale");
    if (v == "rms") p.scale_mode = seds::ScaleMode::Rms;
    else if (v == "max") p.scale_mode = seds::ScaleMode::MaxDistance;
    else if (v == "none") p.scale_mode = seds::ScaleMode::None;
    else {
      p.scale_mode = seds::ScaleMode::Fixed;
      p.fixed_scale = one_number(a, "--scale", 1e-300, 1e300);
      if (!(p.fixed_scale > 0)) throw UsageError("--scale: '" + v + "' (rms, max, none or a positive number)");
    }
  }
  if (a.has("--end-tolerance")) p.end_tolerance = one_number(a, "--end-tolerance", 0.0, 1e9);
  if (a.has("--no-end-check")) p.end_tolerance = 0.0;
  if (a.has("--shift-to-target")) p.shift_to_target = true;
  if (a.has("--subsample")) p.subsample = static_cast<int>(a.get_int("--subsample", 1, 1, 1000000));
}

}  // namespace

std::string training_config(const ParsedArgs& a, seds::TrainConfig& c) {
  std::string note;
  if (a.has("--objective")) {
    const std::string obj = a.get("--objective");
    if (obj == "likelihood") c.seds.objective = seds::Objective::Likelihood;
    else if (obj == "mse") c.seds.objective = seds::Objective::Mse;
    else throw UsageError("--objective: '" + obj + "' (likelihood or mse)");
  }
  if (a.has("--solver")) c.seds.solver = parse_solver(a.get("--solver"));
  const bool unconstrained = c.seds.solver == seds::Solver::NloptBobyqa || c.seds.solver == seds::Solver::NloptLbfgs;
  if (a.has("--stability")) {
    const std::string st = a.get("--stability");
    std::vector<std::string> words = ParsedArgs::to_words(st);
    if (st == "auto") words = {"constraint", "lyapunov"};
    c.stability_candidates.clear();
    for (const auto& w : words) {
      seds::StabilityMode m;
      if (w == "constraint") m = seds::StabilityMode::Constraint;
      else if (w == "parametrised" || w == "parameterised") m = seds::StabilityMode::Parametrised;
      else if (w == "lyapunov") m = seds::StabilityMode::Lyapunov;
      else throw UsageError("--stability: '" + w + "' (constraint, parametrised, lyapunov, auto or a comma-separated list)");
      c.stability_candidates.push_back(m);
    }
    if (c.stability_candidates.empty()) throw UsageError("--stability: no mode given");
    c.seds.stability = c.stability_candidates.front();
    if (c.stability_candidates.size() == 1) c.stability_candidates.clear();
    if (unconstrained)
      for (seds::StabilityMode m : c.stability_candidates.empty() ? std::vector<seds::StabilityMode>{c.seds.stability} : c.stability_candidates)
        if (m != seds::StabilityMode::Parametrised)
          throw UsageError(std::string("--solver ") + seds::to_string(c.seds.solver) + " handles no constraints: --stability parametrised only");
  } else if (unconstrained) {
    c.seds.stability = seds::StabilityMode::Parametrised;
    note = std::string(seds::to_string(c.seds.solver)) + " handles no nonlinear constraints: using --stability parametrised";
  }
  if (a.has("--k")) {
    const std::string k = a.get("--k");
    c.k = k == "auto" ? 0 : static_cast<int>(ParsedArgs::to_int("--k", k, 1, 50));
  }
  c.k_max = static_cast<int>(a.get_int("--k-max", c.k_max, 1, 50));
  if (a.has("--select")) {
    try {
      c.selection = seds::parse_selection(a.get("--select"));
    } catch (const seds::Error& e) {
      throw UsageError(std::string("--select: ") + e.what());
    }
  }
  if (a.has("--criterion")) {
    const std::string v = a.get("--criterion");
    if (v == "vrmse") c.criterion = seds::SelectionCriterion::Vrmse;
    else if (v == "sea") c.criterion = seds::SelectionCriterion::Sea;
    else throw UsageError("--criterion: '" + v + "' (vrmse or sea)");
  }
  if (a.has("--em-tol")) c.em_tolerance = one_number(a, "--em-tol", 0.0, 1.0);
  if (a.has("--tolerance")) {
    c.seds.tolerance = one_number(a, "--tolerance", 0.0, 1.0);
    if (!(c.seds.tolerance > 0)) throw UsageError("--tolerance: must be > 0 (a relative change of the cost)");
  }
  if (a.has("--k-tolerance")) c.selection_tolerance = one_number(a, "--k-tolerance", 0.0, 10.0);
  c.max_folds = static_cast<int>(a.get_int("--folds", c.max_folds, 2, 1000));
  c.threads = static_cast<int>(a.get_int("--threads", c.threads, 0, 1024));
  c.max_training_points = static_cast<int>(a.get_int("--max-points", c.max_training_points, 0, 1000000000));
  c.seed = static_cast<unsigned>(a.get_int("--seed", c.seed, 0, 4294967295L));
  c.seds.max_iterations = static_cast<int>(a.get_int("--max-iter", c.seds.max_iterations, 1, 100000000));
  c.seds.restarts = static_cast<int>(a.get_int("--restarts", c.seds.restarts, 0, 1000));
  if (a.has("--time-limit")) c.seds.time_limit_s = one_number(a, "--time-limit", 0.0, 1e7);
  if (a.has("--max-speed-factor")) c.shaping.max_speed_factor = one_number(a, "--max-speed-factor", 0.0, 1e6);
  if (a.has("--speed-onset-factor")) c.shaping.onset_factor = one_number(a, "--speed-onset-factor", 1e-6, 1e6);
  if (a.has("--min-rate-factor")) c.shaping.min_rate_factor = one_number(a, "--min-rate-factor", 0.0, 1e6);
  if (a.has("--rate-radius-factor")) c.shaping.rate_radius_factor = one_number(a, "--rate-radius-factor", 1e-6, 1e6);
  if (a.has("--approach-rate-factor")) c.shaping.approach_rate_factor = one_number(a, "--approach-rate-factor", 0.0, 1e6);
  if (a.has("--arrival-horizon")) c.shaping.arrival_horizon = one_number(a, "--arrival-horizon", 0.0, 1e6);
  if (a.has("--no-shaping")) {
    c.shaping.max_speed_factor = 0.0;
    c.shaping.min_rate_factor = 0.0;
    c.shaping.approach_rate_factor = 0.0;
    c.shaping.arrival_horizon = 0.0;
  }
  if (c.shaping.max_speed_factor > 0 && !(c.shaping.onset_factor < c.shaping.max_speed_factor))
    throw UsageError("--speed-onset-factor must be below --max-speed-factor (" + std::to_string(c.shaping.max_speed_factor) + ")");
  preprocessing_config(a, c.preprocess);
  return note;
}

std::map<std::string, std::string> given_options(const ParsedArgs& a, const std::set<std::string>& names) {
  std::map<std::string, std::string> out;
  for (const auto& n : names)
    if (a.has(n)) out["cli" + n.substr(1)] = a.get(n);
  return out;
}

}  // namespace pbd::cli::learn
