// pbd experiment — experiment files (issue 12): `check` validates one and lists its cells, `run` runs every cell
// in worker processes on the local cores (resumable), writing RESULTS/results.csv and results.jsonl.
#include "../command.hpp"
#include "common.hpp"

#include "pbd/experiment/runner.hpp"

#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <unistd.h>

namespace pbd::cli::learn {
namespace {

int experiment(const Args& args);

const char* usage_text =
    "  pbd experiment check FILE            validate the file (errors name file:line and key), list its cells\n"
    "  pbd experiment run FILE [--out DIR] [--workers N] [--force] [--retry-failed] [--quiet]\n"
    "      every cell in its own worker process, N at a time (default: the file's run.workers, else the cores);\n"
    "      each result kept in DIR/cells/HASH.json (default DIR: FILE's name + .results), so a killed run\n"
    "      continues where it stopped; finished cells are not recomputed unless --force (failed ones: --retry-failed);\n"
    "      DIR/results.csv and DIR/results.jsonl: one row per cell, every setting and metric.\n"
    "      Exit 0: every cell ok; 1: a cell failed (its reason in the tables) or the file is bad.";

const Command reg{"experiment", "YAML experiment pipelines: validate and run sweeps over data and settings", usage_text,
                  &experiment};

int check(const ParsedArgs& a) {
  if (a.positional.size() != 2) throw UsageError("pbd experiment check FILE");
  const experiment::Experiment e = experiment::load_experiment(a.positional[1]);
  std::cout << experiment::describe(e) << "\n";
  for (const auto& c : e.cells)
    std::cout << c.index << "  " << c.hash << "  " << e.datasets[static_cast<size_t>(c.dataset)].name << "/" << c.motion
              << "  " << e.settings[static_cast<size_t>(c.setting)].label << "\n";
  return 0;
}

int run(const ParsedArgs& a) {
  if (a.positional.size() != 2) throw UsageError("pbd experiment run FILE");
  const std::string file = a.positional[1];
  const experiment::Experiment e = experiment::load_experiment(file);
  experiment::RunOptions o;
  o.out_dir = a.get("--out", std::filesystem::path(file).stem().string() + ".results");
  o.workers = static_cast<int>(a.get_int("--workers", 0, 1, 4096));
  o.force = a.has("--force");
  o.retry_failed = a.has("--retry-failed");
  const bool quiet = a.has("--quiet");
  const bool tty = ::isatty(2) != 0;
  std::cerr << "experiment: " << experiment::describe(e) << "; results in " << o.out_dir << "\n";
  o.on_progress = [&](const experiment::RunProgress& p, const experiment::CellResult* r) {
    if (r && (!r->ok || !quiet))
      std::cerr << (tty ? "\r\033[K" : "") << "experiment: cell " << r->index << " " << r->dataset << "/" << r->motion << " "
                << r->setting << ": " << r->status << (r->reason.empty() ? "" : " (" + r->reason + ")") << "\n";
    if (!quiet && (tty || r)) std::cerr << (tty ? "\r\033[K" : "") << "experiment: " << p.line() << (tty ? "" : "\n") << std::flush;
  };
  // Test hook (tests/experiment): a real kill of this process after N results it computed are on disk.
  const char* kill_after = std::getenv("PBD_EXPERIMENT_TEST_KILL_AFTER");
  if (kill_after) {
    const int n = std::atoi(kill_after);
    o.after_record = [n](int computed) {
      if (computed >= n) ::raise(SIGKILL);
    };
  }
  const auto results = experiment::run_local(e, o);
  if (tty && !quiet) std::cerr << "\n";
  const auto all = experiment::read_results(e, o.out_dir);
  for (const auto& [name, text] : {std::pair<std::string, std::string>{"results.csv", experiment::results_csv(e, all)},
                                   {"results.jsonl", experiment::results_jsonl(all)}}) {
    const std::string path = (std::filesystem::path(o.out_dir) / name).string();
    std::ofstream f(path);
    if (!f || !(f << text)) throw seds::Error(path + ": cannot write the table");
  }
  int failed = 0, resumed = 0;
  for (const auto& r : results) {
    failed += r.ok ? 0 : 1;
    resumed += r.resumed ? 1 : 0;
  }
  std::cerr << "experiment: " << results.size() << " cells: " << results.size() - static_cast<size_t>(failed) << " ok, "
            << failed << " failed (" << results.size() - static_cast<size_t>(resumed) << " computed now, " << resumed
            << " resumed); tables " << o.out_dir << "/results.csv, results.jsonl\n";
  return failed == 0 ? 0 : 1;
}

int experiment(const Args& args) {
  if (wants_help(args)) return print_help(reg);
  const ParsedArgs a(args, {"--out", "--workers"}, {"--force", "--retry-failed", "--quiet"});
  if (a.positional.empty()) throw UsageError("missing SUBCOMMAND (check, run)");
  const std::string sub = a.positional[0];
  try {
    if (sub == "check") return check(a);
    if (sub == "run") return run(a);
  } catch (const experiment::ExperimentError& err) {
    std::cerr << err.what() << "\n";
    return 1;
  }
  throw UsageError("unknown subcommand '" + sub + "' (check, run)");
}

}  // namespace
}  // namespace pbd::cli::learn
