// pbd::experiment — experiment files (config/experiments/*.yaml, issue 12 item 1): which datasets, which protocol,
// which fixed training and preprocessing options, and which grid or list of settings to sweep; the metrics to
// report and how to aggregate them. A plain library (no DDS): `pbd experiment` and the tests use it.
//
// Every error in a file is found before anything runs and names the file, the line and the key
// (`solvers.yaml:12: grid.solver[2]: unknown solver 'slsq' (...)`). Every setting in a grid or list is applied to a
// seds::TrainConfig at load time, so a bad value or an impossible combination (an unconstrained solver with a
// constrained stability mode) is refused there, naming the cell's line.
//
// A cell is one motion of one dataset trained and evaluated with one combination of settings; its key is the
// canonical text of everything that determines it (dataset, motion, protocol, every training and preprocessing
// option, the threads per cell) and its hash a 64-bit FNV-1a of that key, in hex — the name its result is kept
// under. The demos' bytes are not in the key (a runner adds their digest).
#pragma once

#include "pbd/seds/bench.hpp"
#include "pbd/seds/synthetic.hpp"

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace pbd::experiment {

/// A bad experiment file. what() is "FILE:LINE: KEY: message" (LINE omitted when unknown).
class ExperimentError : public std::runtime_error {
public:
  ExperimentError(std::string file, int line, std::string key, const std::string& message);
  std::string file;  ///< the experiment file (as given)
  int line = 0;      ///< 1-based; 0 when unknown
  std::string key;   ///< dotted path of the offending key (`grid.solver[2]`, `datasets[0].path`)
};

/// Where a dataset's motions come from.
enum class DatasetKind {
  Csv,         ///< a folder of CSV files, one motion per file (pbd bench --dataset csv)
  HelloWorld,  ///< the shipped HelloWorld CSV folder (cm)
  Lair,        ///< the shipped LAIR CSV folder (px; its preprocessing defaults: seds::with_dataset_defaults)
  Lasa,        ///< a LASA-layout folder of .mat files the user has
  Synthetic    ///< seeded shapes of pbd::seds::make_synthetic_demos (no files)
};
/// "csv", "helloworld", "lair", "lasa", "synthetic".
const char* to_string(DatasetKind kind);

/// Which demos train and which evaluate.
enum class ProtocolKind {
  All,            ///< every demo trains and evaluates
  Split,          ///< the first `train` demos train, the next `test` evaluate
  LeaveOneDemoOut ///< one fit per demo left out, evaluated on it (a cell = all folds of one motion)
};
struct Protocol {
  ProtocolKind kind = ProtocolKind::All;
  int train = 0;                       ///< Split: N ≥ 1
  int test = 0;                        ///< Split: M ≥ 1
};
/// "all", "split N/M", "leave-one-demo-out".
std::string to_string(const Protocol& p);

/// One entry of `datasets:`.
struct Dataset {
  std::string name;                    ///< unique in the file; defaults to the kind (or the folder's name)
  DatasetKind kind = DatasetKind::Csv;
  std::string path;                    ///< the folder, resolved against the experiment file's folder (not Synthetic);
                                       ///< `${NAME}` and `${NAME:-default}` are replaced from the environment
  std::vector<std::string> motions;    ///< the motions used, sorted (files' stems; synthetic: shape names)
  seds::SyntheticOptions synthetic;    ///< Synthetic: the generator options (shape set per motion)
  bool dataset_defaults = true;        ///< apply seds::with_dataset_defaults before the file's preprocessing
  Protocol protocol;                   ///< its own `protocol:`, else the experiment's
  bool own_protocol = false;           ///< `protocol:` was given in this dataset
  int line = 0;                        ///< where it was given
};

/// How a metric is summarised over the cells of one setting.
enum class Aggregate { Mean, Median, Worst, PerMotion };
const char* to_string(Aggregate a);

/// A metric a cell reports, with the direction that is better.
struct MetricInfo {
  const char* name;         ///< e.g. "test_vrmse"
  bool lower_is_better;     ///< false for fractions of reached demos
  const char* description;  ///< one line, with the unit
};
/// Every metric an experiment may name in `metrics:`.
const std::vector<MetricInfo>& known_metrics();

/// The settings (keys of `train:`, `preprocess:`, `grid:` and `list:` entries) with one-line descriptions.
struct SettingInfo {
  const char* name;
  const char* section;      ///< "train" or "preprocess"
  const char* description;  ///< values accepted and what they set
};
const std::vector<SettingInfo>& known_settings();

/// Applies one setting (a known_settings() name, the value as YAML text) to a training configuration.
/// Throws seds::Error with a message naming the value and what is accepted (the loader adds file, line and key).
void apply_setting(seds::TrainConfig& config, const std::string& name, const std::string& value);

/// Checks a configuration's combinations (an unconstrained solver with a constrained mode, onset ≥ max speed).
/// Throws seds::Error saying which.
void check_config(const seds::TrainConfig& config);

/// One cell: a motion of a dataset with one combination of the swept settings.
struct Cell {
  int index = 0;                       ///< 0-based, in expansion order (dataset, motion, then grid/list order)
  int dataset = 0;                     ///< index into Experiment::datasets
  std::string motion;
  int setting = 0;                     ///< index into Experiment::settings (the combination)
  std::string key;                     ///< canonical text of everything that determines the cell
  std::string hash;                    ///< 16 hex digits: FNV-1a 64 of key
};

/// One combination of swept settings (an entry of the grid's product or of the list).
struct Setting {
  std::map<std::string, std::string> values;  ///< swept setting → value (YAML text, as written)
  std::string label;                   ///< "solver=slsqp stability=constraint" (sorted by name); "default" if none
  int line = 0;                        ///< the list entry's line, or the grid's
};

/// A validated experiment.
struct Experiment {
  std::string file;                    ///< as given
  std::string name;                    ///< `name:` (default: the file's stem)
  std::string description;             ///< `description:` (optional)
  std::vector<Dataset> datasets;
  Protocol protocol;                   ///< the default of the datasets (each may give its own)
  std::map<std::string, std::string> fixed;   ///< `train:` and `preprocess:` settings (name → value text)
  std::vector<std::string> swept;      ///< the swept setting names, in the file's order
  std::vector<Setting> settings;       ///< the combinations, after `exclude:`
  std::vector<std::string> metrics;    ///< reported metrics (known_metrics names), in order
  std::vector<Aggregate> aggregates;   ///< how they are summarised
  int threads_per_cell = 1;            ///< `run.threads_per_cell`: training threads of one cell (results do not
                                       ///< depend on where it ran: fixed), ≥ 1
  int workers = 0;                     ///< `run.workers`: cells run at once; 0 = the machine's cores
  double cell_timeout_s = 0.0;         ///< `run.cell_timeout_s`: a cell still running after this fails; 0 = none
  std::vector<Cell> cells;             ///< every cell, expanded
};

/// Options of the loader.
struct LoadOptions {
  bool check_data = true;   ///< dataset folders must exist and hold the named motions (false: only the syntax; a
                            ///< folder dataset without `motions:` then has no cells)
};

/// Parses experiment text; `file` names it in errors and relative paths resolve against its folder.
/// Throws ExperimentError naming file, line and key on the first problem.
Experiment parse_experiment(const std::string& text, const std::string& file, const LoadOptions& options = {});
/// Reads and parses a file (an unreadable file is named).
Experiment load_experiment(const std::string& path, const LoadOptions& options = {});

/// The training configuration of a cell: seds defaults, the dataset's defaults (if asked), the fixed settings,
/// then the cell's swept settings; threads = threads_per_cell.
seds::TrainConfig cell_config(const Experiment& e, const Cell& cell);

/// The demonstrations of one motion of a dataset (files read with seds::load_demos; synthetic generated).
/// Throws seds::Error naming the file.
seds::DemoSet load_motion(const Dataset& dataset, const std::string& motion);

/// FNV-1a 64-bit of bytes, as 16 lower-case hex digits.
std::string fnv1a_hex(const std::string& bytes);

/// One paragraph: datasets, motions, protocol, swept settings and the number of cells.
std::string describe(const Experiment& e);

}  // namespace pbd::experiment
