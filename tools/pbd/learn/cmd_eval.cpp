// pbd eval — metrics of a model on demonstrations, per demo and overall.
#include "../command.hpp"
#include "common.hpp"

#include "pbd/seds/bench.hpp"

#include <iostream>

namespace pbd::cli::learn {
namespace {

int run_eval(const Args& args);

const Command reg{"eval", "metrics of a model on demonstrations (per demo and overall)",
                  "  pbd eval MODEL.yaml DEMOS... [--units U]\n"
                  "  DEMOS: CSV files, LASA .mat files or folders. Reproductions start at each demo's first point and\n"
                  "  follow its own time grid (explicit Euler).",
                  &run_eval};

int eval(const Args& args) {
  const ParsedArgs a(args, {"--units"});
  if (a.positional.size() < 2) throw UsageError("need MODEL and at least one demonstration file or folder");
  const seds::DsModel model = load_model_file(a.positional[0]);
  seds::DemoSet demos = seds::load_demos({a.positional.begin() + 1, a.positional.end()});
  if (a.has("--units")) demos.units = a.get("--units");
  const seds::Evaluation e = seds::evaluate_model(model, demos);
  std::cout << "model '" << model.name << "' (d = " << model.d << ", K = " << model.k() << ", " << model.solver
            << ", stability margin " << model.stability_margin << ") on " << demos.demos.size() << " demos of '" << demos.name
            << "':\n\n"
            << seds::evaluation_markdown(e, demos, model.units);
  return 0;
}

int run_eval(const Args& args) {
  try {
    return eval(args);
  } catch (const UsageError& e) {
    return usage_error(reg, e.what());
  }
}

}  // namespace
}  // namespace pbd::cli::learn
