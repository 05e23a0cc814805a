// pbd::seds — the reusable part of `pbd train` and `pbd bench`: train one motion end to end
// (preprocessing → K by BIC or fixed → EM → SEDS), evaluate a model on demonstrations (the metrics of
// metrics.hpp per demo and overall), and run a stated protocol over a folder of motions with Markdown/CSV
// tables.
//
// Protocols: "all" trains on every demo and evaluates on the same demos; "split:N/M" trains on the first N
// demos of each motion and evaluates on the next M (the table shows train and test figures). A motion with
// fewer than N + M demos is reported as skipped.
#pragma once

#include "pbd/seds/gmm.hpp"
#include "pbd/seds/seds.hpp"
#include "pbd/seds/types.hpp"

#include <functional>
#include <string>
#include <vector>

namespace pbd::seds {

// ------------------------------------------------------------------------------------------------------
// Loading demonstrations

/// Reads demonstrations of ONE motion from CSV files, LASA .mat files and folders (io.hpp: read_demos), merged
/// in the order given; named after the first path. Throws Error naming file and row / demo for malformed input,
/// and if the demos' dimensions differ.
DemoSet load_demos(const std::vector<std::string>& paths);

// ------------------------------------------------------------------------------------------------------
// Training one motion

/// Everything `train_motion` needs besides the demonstrations.
struct TrainConfig {
  SedsOptions seds;               ///< optimiser options (objective, stability, solver, iterations, restarts, seed)
  int k = 0;                      ///< number of Gaussians; 0 = choose by BIC over [k_min, k_max]
  int k_min = 1;                  ///< BIC range, lower end, ≥ 1
  int k_max = 8;                  ///< BIC range, upper end (clipped to what the data support), ≥ k_min
  int resample = 0;               ///< resample every demo to this many points before training (0 = keep), else ≥ 3
  Eigen::VectorXd target;         ///< attractor in original units; empty = from the data (mean end point)
  bool shift_to_goal = false;     ///< translate every demo so that it ends exactly at the target (LAIR-style data)
  bool smooth = false;            ///< smooth positions before differentiating (raw, quantised data such as LAIR)
  int em_restarts = 3;            ///< k-means restarts of the EM initialisation, ≥ 1
  unsigned seed = 1;              ///< seeds k-means/EM and SEDS (overrides seds.seed)
};

/// What `train_motion` produced.
struct TrainOutcome {
  SedsResult result;              ///< the SEDS result (model, status, evaluations, margin, ...)
  TrainingSet training;           ///< the normalised training data that was fitted
  DemoSet prepared;               ///< the demos after shifting/resampling, original units (what metrics compare to)
  BicTable bic;                   ///< BIC table when K was chosen automatically (rows empty otherwise)
  int k = 0;                      ///< the K used
  double em_seconds = 0.0;        ///< wall-clock time of BIC + EM [s]
  double seconds = 0.0;           ///< wall-clock time of the whole call (preprocessing + EM + SEDS) [s]
};

/// Trains a SEDS model on one motion. Throws Error on bad data or options (naming the demo / option);
/// an optimisation that fails is reported in result.status, not thrown.
TrainOutcome train_motion(const DemoSet& demos, const TrainConfig& config, const ProgressCallback& progress = {});

// ------------------------------------------------------------------------------------------------------
// Evaluating a model on demonstrations

/// The metrics of one demonstration (or their mean over several), original units. See docs/metrics.md.
struct MotionMetrics {
  int demos = 0;                  ///< how many demonstrations the figures cover
  double vrmse = 0.0;             ///< velocity RMSE sqrt(mean ‖f(ξ) − ξ̇‖²) [unit/s]
  double direction_error = 0.0;   ///< mean |1 − cos∠(f(ξ), ξ̇)|
  double swept_area = 0.0;        ///< swept error area between reproduction and demo [unit²] (mean per demo)
  double dtw = 0.0;               ///< DTW distance, unnormalised, Euclidean local cost [unit] (mean per demo)
  double frechet = 0.0;           ///< discrete Fréchet distance [unit] (mean per demo)
  double final_error = 0.0;       ///< ‖x̂(T) − target‖ at the demo's duration [unit] (mean per demo)
};

/// Per-demo and overall metrics of a model on a set of demonstrations.
struct Evaluation {
  std::vector<MotionMetrics> per_demo;  ///< one entry per demo (demos = 1)
  MotionMetrics overall;                ///< vrmse and direction error over all points; the others the mean per demo
  std::vector<Eigen::MatrixXd> reproductions;  ///< each demo reproduced from its first point on its own time grid (d×N)
};

/// Evaluates `model` on `demos` (original units; velocities from the file or by finite differences).
/// Throws Error naming the demo if its dimension differs from the model's.
Evaluation evaluate_model(const DsModel& model, const DemoSet& demos);

/// The same metrics table as printed by `pbd eval` (Markdown).
std::string evaluation_markdown(const Evaluation& e, const DemoSet& demos, const std::string& units);

// ------------------------------------------------------------------------------------------------------
// Benchmarks over a folder of motions

/// Where the motions come from.
enum class BenchDataset {
  Lasa,        ///< LASA Handwriting .mat files in the user's folder (never shipped)
  Csv,         ///< a folder of CSV files, one motion per file
  Lair,        ///< CSV folder of the LAIR dataset: shift each demo to the goal, smooth (raw pixels)
  HelloWorld   ///< CSV folder of the HelloWorld dataset (units cm)
};
/// "lasa", "csv", "lair", "helloworld" (case-insensitive); throws Error otherwise.
BenchDataset parse_bench_dataset(const std::string& name);
const char* to_string(BenchDataset d);

/// Which demos train and which evaluate.
struct BenchProtocol {
  int train = 0;                  ///< 0: all demos train and evaluate; else the first `train` demos train
  int test = 0;                   ///< with train > 0: the `test` demos after them evaluate (> 0)
};
/// "all" or "split:N/M" (N, M ≥ 1); throws Error otherwise.
BenchProtocol parse_protocol(const std::string& text);
/// One sentence describing the protocol, for table headers.
std::string describe(const BenchProtocol& p);

/// A benchmark run.
struct BenchOptions {
  BenchDataset dataset = BenchDataset::Csv;  ///< kind of folder
  std::string data_dir;           ///< the folder with the motion files
  std::vector<std::string> shapes;  ///< motions to run (file stems); empty = every motion in the folder
  BenchProtocol protocol;         ///< train/test split
  TrainConfig train;              ///< training options (the dataset kind may set shift_to_goal / smooth)
};

/// One motion's line in the tables.
struct BenchRow {
  std::string motion;             ///< file stem
  std::string units;              ///< length unit of the figures
  int k = 0;                      ///< K used
  int n_train = 0;                ///< demos trained on
  int n_test = 0;                 ///< demos evaluated on (= n_train for "all")
  MotionMetrics train;            ///< metrics on the training demos
  MotionMetrics test;             ///< metrics on the test demos (= train for "all")
  double seconds = 0.0;           ///< training time (preprocessing + EM + SEDS) [s]
  int evaluations = 0;            ///< cost evaluations of the optimiser
  double stability_margin = 0.0;  ///< max_k λ_max(A_k + A_kᵀ) (< 0: stable)
  std::string status;             ///< SEDS status, "skipped: ..." or "error: ..."
  bool ok = false;                ///< a model was trained and evaluated
};

/// Result of a benchmark run.
struct BenchReport {
  BenchOptions options;           ///< what was run
  std::vector<BenchRow> rows;     ///< one per motion, in the order run
};

/// The motions (file stems, sorted) the run would use; throws Error if the folder does not exist, has no
/// motion files, or a requested shape is missing (naming it and the folder).
std::vector<std::string> bench_motions(const BenchOptions& options);

/// Applies the dataset kind's defaults to the training options (LAIR: shift to goal + smoothing).
BenchOptions with_dataset_defaults(BenchOptions options);

/// Runs the protocol over the motions; `on_motion(i, n, row)` is called after each motion (for progress).
/// Errors on one motion (bad file, failed training) go into that row's status, the run goes on.
BenchReport run_bench(const BenchOptions& options,
                      const std::function<void(int i, int n, const BenchRow& row)>& on_motion = {},
                      const ProgressCallback& progress = {});

/// Markdown tables: a header stating dataset, folder, protocol and training options; per-motion rows; overall
/// (mean over trained motions) row.
std::string bench_markdown(const BenchReport& report);
/// CSV: one line per motion plus an "overall" line; a header line with the column names.
std::string bench_csv(const BenchReport& report);

}  // namespace pbd::seds
