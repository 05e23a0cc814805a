// pbd::experiment — running the cells of an experiment (issue 12 item 2): one cell trained and evaluated by its
// protocol (run_cell), the cells' results as JSON lines and a tidy CSV table, and the local runner: every cell in
// its own worker process (fork), at most `workers` at a time, each result kept in RESULTS/cells/HASH.json as soon
// as it is known (written to a temporary file and renamed), so a killed run continues where it stopped and a
// finished cell is never recomputed unless asked. A cell that throws, returns no model, crashes its worker (signal)
// or runs over the timeout is recorded as failed with the reason; the other cells go on.
#pragma once

#include "pbd/experiment/experiment.hpp"

#include <functional>
#include <map>
#include <string>
#include <vector>

namespace pbd::experiment {

/// The outcome of one cell.
struct CellResult {
  std::string hash;                    ///< the cell's result key (cell_result_hash)
  int index = 0;                       ///< Cell::index
  std::string dataset;                 ///< Dataset::name
  std::string motion;
  std::string setting;                 ///< Setting::label
  std::map<std::string, std::string> settings;  ///< every fixed and swept setting of the cell (name → value text)
  bool ok = false;                     ///< a model was trained and evaluated
  std::string status;                  ///< "ok" or "failed"
  std::string reason;                  ///< why it failed, or the SEDS status / notes when ok
  std::map<std::string, double> metrics;  ///< known_metrics() names (NaN: not available)
  double wall_seconds = 0.0;           ///< wall-clock time of the cell in its worker [s]
  bool resumed = false;                ///< run_local found it finished in the results folder (not serialised)
};

/// The key a cell's result is kept under: FNV-1a of Cell::key plus the digest of the motion's file bytes (file
/// datasets; synthetic demos are determined by the key). Throws seds::Error naming an unreadable file.
std::string cell_result_hash(const Experiment& e, const Cell& cell);

/// Trains and evaluates one cell by the experiment's protocol, in this thread. Never throws: an error (bad data,
/// failed fit) is a failed result with the reason. Deterministic for a given cell except the times.
CellResult run_cell(const Experiment& e, const Cell& cell);

/// One JSON line (no newline) and its inverse (throws seds::Error naming the problem).
std::string to_json_line(const CellResult& r);
CellResult parse_json_line(const std::string& line);

/// Results in cell order as JSON lines and as a CSV table: index, hash, dataset, motion, every setting, status,
/// every metric, wall_seconds, reason (one header line).
std::string results_jsonl(const std::vector<CellResult>& results);
std::string results_csv(const Experiment& e, const std::vector<CellResult>& results);

/// What the runner reports after each event.
struct RunProgress {
  int total = 0;                       ///< cells of this run
  int done = 0;                        ///< finished (ok or failed), including resumed
  int resumed = 0;                     ///< of which found finished in the results folder
  int running = 0;
  int failed = 0;
  double eta_s = -1.0;                 ///< estimated time left [s]; < 0 unknown
  std::string line() const;            ///< "12/40 done (4 resumed), 2 running, 1 failed, ETA 1 min 5 s"
};

struct RunOptions {
  std::string out_dir;                 ///< results folder (cells/ inside; results.csv, results.jsonl written there)
  int workers = 0;                     ///< cells at once; 0 = Experiment::workers, else the machine's cores
  bool force = false;                  ///< recompute every cell
  bool retry_failed = false;           ///< recompute the cells recorded as failed
  std::function<void(const RunProgress&, const CellResult* finished)> on_progress;  ///< after each event
  std::function<void(int computed)> after_record;   ///< after each result computed by this run is on disk (tests)
};

/// Runs every cell of `cells` (indices into e.cells; empty = all) as above. Returns the results in cell order.
/// Throws seds::Error when the results folder cannot be made or a stored result cannot be read (naming the file).
std::vector<CellResult> run_local(const Experiment& e, const RunOptions& options, const std::vector<int>& cells = {});

/// The stored results of a folder's cells/ (in cell order of `e`, only cells of `e`); missing cells skipped.
std::vector<CellResult> read_results(const Experiment& e, const std::string& out_dir);

}  // namespace pbd::experiment
