// pbd train — learn a SEDS model from demonstrations (a thin shell over pbd::seds::train_motion, evaluate and
// save_model).
#include "../command.hpp"
#include "common.hpp"

#include "pbd/seds/bench.hpp"
#include "pbd/seds/ds.hpp"
#include "pbd/seds/metrics.hpp"
#include "pbd/seds/model_io.hpp"

#include <algorithm>
#include <iomanip>
#include <iostream>

#ifdef PBD_CLI_FRAMEWORK
#include "../framework/train_watch.hpp"
#endif

namespace pbd::cli::learn {
namespace {

int train(const Args& args);

const std::string usage_text = std::string(
    "  pbd train DEMOS... -o MODEL.yaml [--units U] [--name NAME] [--quiet] [options below]\n"
    "  DEMOS: CSV files (demo,t,x,y[,z],vx,vy[,vz]), LASA .mat files or folders of them: ONE motion.\n"
    "  --k auto (default) chooses K over 1..--k-max (default 8) by cross-validation over the demos (--select cv) or BIC\n"
    "  (--select bic); --stability auto also chooses between constraint and lyapunov. Progress goes to stderr. The model file\n"
    "  (pbdds-ds-model YAML) records K, seed, objective, stability, solver, preprocessing and the training metrics.\n") +
    training_usage()
#ifdef PBD_CLI_FRAMEWORK
    + "\n" + pbd::cli::fw::train_watch_usage
#endif
    ;

const Command reg{"train", "train a SEDS model from demonstrations (CSV, .mat or folders)", usage_text.c_str(), &train};

int train(const Args& args) {
  if (wants_help(args)) return print_help(reg);
#ifdef PBD_CLI_FRAMEWORK
  if (std::find(args.begin(), args.end(), "--watch") != args.end()) return pbd::cli::fw::train_watch(reg, args);
#endif
  seds::TrainConfig cfg;
  auto names = training_option_names();
  names.insert({"-o", "--output", "--units", "--name"});
  const ParsedArgs a(args, names, training_flag_names());
  const std::string note = training_config(a, cfg);
  const std::string output = a.get("-o", a.get("--output"));
  if (output.empty()) throw UsageError("missing -o MODEL.yaml");
  if (a.positional.empty()) throw UsageError("no demonstrations given");

  seds::DemoSet demos = seds::load_demos(a.positional);
  if (a.has("--units")) demos.units = a.get("--units");
  if (a.has("--name")) demos.name = a.get("--name");
  std::cout << "motion '" << demos.name << "': " << demos.demos.size() << " demos, d = " << demos.dim() << ", units "
            << demos.units << "\n";
  if (!note.empty()) std::cout << "note: " << note << "\n";
  ProgressPrinter progress(a.has("--quiet"));
  const seds::TrainOutcome out = seds::train_motion(demos, cfg, progress.callback());
  progress.finish();
  const auto& r = out.result;
  std::cout << "preprocessing: " << out.training.preprocessing << "\n";
  if (!out.selection.empty()) std::cout << "\n" << seds::selection_markdown(out.selection, demos.units) << "\n";
  std::cout << "K = " << out.k
            << (out.selection.empty() ? std::string(" (given)")
                                      : std::string(" (by ") + seds::to_string(out.selection.method) + ", " +
                                            seconds_text(out.selection_seconds) + ")")
            << "\n"
            << "solver " << r.solver << ", objective " << seds::to_string(cfg.seds.objective) << ", stability "
            << seds::to_string(r.model.stability) << ", status " << seds::to_string(r.status)
            << (r.message.empty() ? "" : " — " + r.message) << "\n"
            << "training time " << seconds_text(out.seconds) << " ("
            << (out.selection.empty() ? std::string() : "selection " + seconds_text(out.selection_seconds) + "; ")
            << "this fit: EM " << seconds_text(out.em_seconds) << ", SEDS " << seconds_text(r.seconds) << "), "
            << r.evaluations << " cost evaluations, " << r.iterations << " iterations, " << r.runs << " run(s), "
            << r.num_parameters << " parameters\n"
            << "cost " << std::setprecision(6) << r.initial_cost << " → " << r.final_cost << "\n"
            << "stability margin " << seds::stability_margin_formula(r.model) << " = " << std::setprecision(4) << r.stability_margin
            << (r.stability_margin < 0 ? " (stable)" : " (NOT stable)") << "\n";
  if (out.arrival.demos > 0) std::cout << "arrival: " << out.arrival.note() << "\n";
  if (r.status == seds::TrainStatus::Failed || r.model.k() == 0) {
    std::cerr << "pbd train: training failed: " << r.message << "\n";
    return 1;
  }
  const seds::MetricsReport ev = seds::evaluate(r.model, out.prepared);
  std::cout << "\nmetrics on the training demos (after preprocessing):\n\n"
            << seds::metrics_markdown(ev, out.prepared, r.model.units) << "\n";
  auto opts = given_options(a, training_option_names());
  for (const auto& [k, v] : given_options(a, training_flag_names())) opts[k] = v;
  std::string files;
  for (const auto& p : a.positional) files += (files.empty() ? "" : ",") + p;
  opts["data"] = files;
  seds::save_model(output, seds::model_file(out, cfg, &ev, opts));
  std::cout << "model written to " << output << "\n";
  return 0;
}

}  // namespace
}  // namespace pbd::cli::learn
