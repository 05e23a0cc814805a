// Shared pieces of the learning subcommands: SEDS and preprocessing option parsing, the live progress line.
// Everything else (preprocessing, metrics, model files) is the library's (pbd/seds/*.hpp).
#pragma once

#include "args.hpp"

#include "pbd/seds/bench.hpp"
#include "pbd/seds/seds.hpp"
#include "pbd/seds/types.hpp"

#include <map>
#include <set>
#include <string>

namespace pbd::cli::learn {

/// Options common to `train` and `bench` that take a value.
inline const std::set<std::string>& training_option_names() {
  static const std::set<std::string> s{"--solver",     "--objective", "--stability", "--k",        "--k-max",
                                       "--seed",       "--max-iter",  "--restarts",  "--time-limit",
                                       "--select", "--criterion", "--k-tolerance", "--folds", "--threads", "--max-points", "--em-tol", "--tolerance",
                                       // shaping of the trained model (pbd::seds::ShapingConfig)
                                       "--max-speed-factor", "--speed-onset-factor", "--min-rate-factor",
                                       "--rate-radius-factor", "--approach-rate-factor", "--arrival-horizon",
                                       // preprocessing (pbd::seds::PreprocessOptions)
                                       "--velocity",   "--sg-window", "--sg-order",  "--trim",     "--resample",
                                       "--resample-mode", "--target", "--scale",     "--end-tolerance", "--subsample"};
  return s;
}
/// Flags common to `train` and `bench`.
inline const std::set<std::string>& training_flag_names() {
  static const std::set<std::string> s{"--shift-to-target", "--sg-smooth", "--no-end-check", "--quiet", "--no-shaping"};
  return s;
}
/// Usage text of the common options.
inline const char* training_usage() {
  return "  SEDS:  [--solver ipopt|cobyla|bobyqa|slsqp|auglag|mma|ccsaq|lbfgs|auto] [--objective likelihood|mse]\n"
         "         [--stability constraint|parametrised|lyapunov|auto|MODE,MODE..] [--k N|auto] [--k-max N] [--seed N]\n"
         "         [--max-iter N] [--restarts N] [--time-limit S] [--max-points N] (fit on every n-th sample, at most N; 0 = all)\n"
         "         [--em-tol NATS] (EM stops when the mean log-likelihood per point changes less)\n"
         "         [--tolerance REL] (the optimiser stops when the cost changes by less than REL relative; default 1e-6)\n"
         "  K selection (--k auto): [--select cv|bic] [--criterion vrmse|sea] [--k-tolerance FRACTION] [--folds N]\n"
         "         [--threads N] (candidates in parallel; 0 = all cores)\n"
         "  Shaping of the executed field (pbd::seds::ShapingConfig; stored in the model): [--max-speed-factor F]\n"
         "         [--speed-onset-factor F] (speed limit F × the demos' 99th-percentile speed, 0 = none) [--min-rate-factor F]\n"
         "         [--rate-radius-factor F] (speed floor: rate F / the lower quartile of the demos' durations within F × their start\n"
         "         distance of the target, 0 = none) [--approach-rate-factor F] (distance to the target shrinks at\n"
         "         least at rate F / that duration, 0 = none) [--arrival-horizon H] (after the fit, if a training demo's\n"
         "         reproduction does not reach the target within H × its duration, the speed floor and approach term are\n"
         "         raised until every one does; default 2, 0 = off) [--no-shaping] (all of these off)\n"
         "  Preprocessing (pbd::seds::preprocess): [--velocity fd|sg|recorded] [--sg-window N] [--sg-order N] [--sg-smooth]\n"
         "         [--trim FRACTION] [--resample N[:time|:arclength]] [--resample-mode time|arclength] [--target x,y,..]\n"
         "         [--scale rms|max|none|VALUE] [--end-tolerance FRACTION] [--no-end-check] [--shift-to-target]\n"
         "         [--subsample N]\n";
}

/// Solver from the CLI name: ipopt, cobyla, bobyqa, slsqp, auglag, mma, ccsaq, lbfgs, auto (or the library
/// spelling nlopt:slsqp, ...).
seds::Solver parse_solver(const std::string& s);

/// Applies the parsed options to `c` (which holds the defaults, e.g. a dataset's preprocessing defaults): only
/// options that were given change it. UsageError on bad values. Returns a note for the user when a default was
/// adapted (e.g. bobyqa/lbfgs need the parametrised model), else "".
std::string training_config(const ParsedArgs& a, seds::TrainConfig& c);

/// The given command-line options as "--name value" pairs, for TrainingInfo::options of a model file.
std::map<std::string, std::string> given_options(const ParsedArgs& a, const std::set<std::string>& names);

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

/// "1.23 s", "850 ms"
std::string seconds_text(double s);

}  // namespace pbd::cli::learn
