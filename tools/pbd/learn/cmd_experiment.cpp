// pbd experiment — experiment files (issue 12): `check` validates one and lists its cells, `run` runs every cell
// in worker processes on the local cores (resumable), writing RESULTS/results.csv and results.jsonl.
#include "../command.hpp"
#include "common.hpp"

#include "pbd/experiment/plots.hpp"
#include "pbd/experiment/report.hpp"
#include "pbd/experiment/runner.hpp"

#include <algorithm>
#include <csignal>
#include <map>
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
    "      Exit 0: every cell ok; 1: a cell failed (its reason in the tables) or the file is bad.\n"
    "      --shard I/N: only the cells whose index modulo N is I (0 <= I < N); without it, SLURM_ARRAY_TASK_ID and\n"
    "      SLURM_ARRAY_TASK_COUNT (minus SLURM_ARRAY_TASK_MIN) choose the shard of a job array.\n"
    "  pbd experiment merge FILE DIR... -o OUT    join shards' results folders into OUT (tables of every cell;\n"
    "      exit 1 if a cell has no result in any of them, naming how many)\n"
    "  pbd experiment report FILE [--out DIR] [-o REPORT.md]   Markdown tables (best setting per metric, rankings,\n"
    "      per motion, failed cells) from DIR's results (default REPORT: DIR/report.md; also on stdout)\n"
    "  pbd experiment compare A B [--tolerance REL] [--times]   A, B: results folders or results.jsonl files;\n"
    "      differences beyond REL (default 0.01) flagged better/worse; exit 0 same, 1 different";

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
  std::vector<int> cells;
  std::string shard = a.get("--shard");
  if (shard.empty()) {
    const char* id = std::getenv("SLURM_ARRAY_TASK_ID");
    const char* count = std::getenv("SLURM_ARRAY_TASK_COUNT");
    const char* min = std::getenv("SLURM_ARRAY_TASK_MIN");
    if (id && count) {
      const long i = ParsedArgs::to_int("SLURM_ARRAY_TASK_ID", id, 0, 1000000000) -
                     (min ? ParsedArgs::to_int("SLURM_ARRAY_TASK_MIN", min, 0, 1000000000) : 0);
      shard = std::to_string(i) + "/" + count;
    }
  }
  if (!shard.empty()) {
    const auto slash = shard.find('/');
    if (slash == std::string::npos) throw UsageError("--shard: '" + shard + "' (I/N, 0 <= I < N)");
    const long n = ParsedArgs::to_int("--shard N", shard.substr(slash + 1), 1, 1000000000);
    const long i = ParsedArgs::to_int("--shard I", shard.substr(0, slash), 0, n - 1);
    for (const auto& c : e.cells)
      if (c.index % n == i) cells.push_back(c.index);
    std::cerr << "experiment: shard " << i << "/" << n << ": " << cells.size() << " of " << e.cells.size() << " cells\n";
    if (cells.empty()) {
      std::cerr << "experiment: nothing to do in this shard\n";
      return 0;
    }
  }
  const auto results = experiment::run_local(e, o, cells);
  if (tty && !quiet) std::cerr << "\n";
  auto all = experiment::read_results(e, o.out_dir);
  if (!cells.empty())
    all.erase(std::remove_if(all.begin(), all.end(),
                             [&](const experiment::CellResult& r) {
                               return std::find(cells.begin(), cells.end(), r.index) == cells.end();
                             }),
              all.end());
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

void write_file(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  if (!f || !(f << text)) throw seds::Error(path + ": cannot write");
}

std::string read_file(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw seds::Error(path + ": cannot read");
  return std::string((std::istreambuf_iterator<char>(f)), {});
}

int merge(const ParsedArgs& a) {
  if (a.positional.size() < 3) throw UsageError("pbd experiment merge FILE DIR... -o OUT");
  if (!a.has("-o")) throw UsageError("missing -o OUT");
  const experiment::Experiment e = experiment::load_experiment(a.positional[1]);
  const std::filesystem::path out = a.get("-o");
  std::filesystem::create_directories(out / "cells");
  std::map<int, experiment::CellResult> all;
  int conflicts = 0;
  for (size_t i = 2; i < a.positional.size(); ++i) {
    const std::string dir = a.positional[i];
    if (!std::filesystem::is_directory(std::filesystem::path(dir) / "cells"))
      throw seds::Error(dir + ": not a results folder (no cells/ in it)");
    for (auto& r : experiment::read_results(e, dir)) {
      const auto it = all.find(r.index);
      if (it != all.end()) {
        if (experiment::to_json_line(it->second) != experiment::to_json_line(r) && it->second.metrics != r.metrics) {
          ++conflicts;
          std::cerr << "experiment: cell " << r.index << " (" << r.hash << ") differs between the shards; the first kept\n";
        }
        continue;
      }
      all[r.index] = r;
    }
  }
  std::vector<experiment::CellResult> rs;
  for (auto& [i, r] : all) {
    write_file((out / "cells" / (r.hash + ".json")).string(), experiment::to_json_line(r) + "\n");
    rs.push_back(r);
  }
  write_file((out / "results.csv").string(), experiment::results_csv(e, rs));
  write_file((out / "results.jsonl").string(), experiment::results_jsonl(rs));
  const size_t missing = e.cells.size() - rs.size();
  std::cerr << "experiment: merged " << rs.size() << " of " << e.cells.size() << " cells into " << out.string()
            << (missing ? " (" + std::to_string(missing) + " without a result)" : "")
            << (conflicts ? ", " + std::to_string(conflicts) + " differing duplicates" : "") << "\n";
  return missing == 0 ? 0 : 1;
}

int report(const ParsedArgs& a) {
  if (a.positional.size() != 2) throw UsageError("pbd experiment report FILE [--out DIR] [-o REPORT.md]");
  const std::string file = a.positional[1];
  const experiment::Experiment e = experiment::load_experiment(file);
  const std::string dir = a.get("--out", std::filesystem::path(file).stem().string() + ".results");
  const auto rs = experiment::read_results(e, dir);
  if (rs.empty()) throw seds::Error(dir + ": no results of this experiment (run pbd experiment run first)");
  std::string md = experiment::report_markdown(e, rs);
  const std::string path = a.get("-o", (std::filesystem::path(dir) / "report.md").string());
  md += "## Plots\n\n";
  for (const auto& m : e.metrics) {
    const std::string png = m + "_by_setting.png";
    experiment::plot_setting_bars(e, rs, m, (std::filesystem::path(path).parent_path() / png).string());
    md += "![" + m + " by setting](" + png + ")\n\n";
  }
  write_file(path, md);
  std::cout << md;
  std::cerr << "experiment: report written to " << path << "\n";
  return 0;
}

std::vector<experiment::CellResult> results_of(const std::string& p) {
  const std::string file = std::filesystem::is_directory(p) ? (std::filesystem::path(p) / "results.jsonl").string() : p;
  return experiment::parse_results_jsonl(read_file(file), file);
}

int compare(const ParsedArgs& a) {
  if (a.positional.size() != 3) throw UsageError("pbd experiment compare A B");
  experiment::CompareOptions o;
  if (a.has("--tolerance")) {
    const auto v = ParsedArgs::to_doubles("--tolerance", a.get("--tolerance"));
    if (v.size() != 1 || !(v[0] >= 0)) throw UsageError("--tolerance: one relative tolerance >= 0");
    o.relative_tolerance = v[0];
  }
  o.include_times = a.has("--times");
  const auto c = experiment::compare_results(results_of(a.positional[1]), results_of(a.positional[2]), o, a.positional[1],
                                             a.positional[2]);
  std::cout << c.markdown;
  return c.same() ? 0 : 1;
}

int experiment(const Args& args) {
  if (wants_help(args)) return print_help(reg);
  const ParsedArgs a(args, {"--out", "--workers", "--shard", "-o", "--tolerance"}, {"--force", "--retry-failed", "--quiet", "--times"});
  if (a.positional.empty()) throw UsageError("missing SUBCOMMAND (check, run, merge, report, compare)");
  const std::string sub = a.positional[0];
  try {
    if (sub == "check") return check(a);
    if (sub == "run") return run(a);
    if (sub == "merge") return merge(a);
    if (sub == "report") return report(a);
    if (sub == "compare") return compare(a);
  } catch (const experiment::ExperimentError& err) {
    std::cerr << err.what() << "\n";
    return 1;
  }
  throw UsageError("unknown subcommand '" + sub + "' (check, run, merge, report, compare)");
}

}  // namespace
}  // namespace pbd::cli::learn
