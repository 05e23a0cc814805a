// pbd::seds — the reusable part of `pbd train` and `pbd bench`: train one motion end to end (preprocess.hpp → K
// fixed or chosen by cross-validation over demos, or BIC → EM → SEDS → shaping), model files of a run
// (model_io.hpp), metrics tables (metrics.hpp: evaluate), and a stated protocol over a folder of motions with Markdown/CSV tables.
// Nothing here re-implements preprocessing, metrics or file formats: it only composes the core.
//
// Protocols: "all" trains on every demo and evaluates on the same demos; "split:N/M" trains on the first N
// demos of each motion and evaluates on the next M (the table shows train and test figures). A motion with
// fewer than N + M demos is reported as skipped.
#pragma once

#include "pbd/seds/gmm.hpp"
#include "pbd/seds/metrics.hpp"
#include "pbd/seds/model_io.hpp"
#include "pbd/seds/preprocess.hpp"
#include "pbd/seds/seds.hpp"
#include "pbd/seds/types.hpp"

#include <functional>
#include <map>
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

/// How `train_motion` sets the model's VelocityShaping (types.hpp) from the demonstrations it trained on (after
/// preprocessing, original units). Reference speed v_ref: the largest over demos of each demo's 99th-percentile
/// speed; reference duration T_ref: the lower quartile of the demos' durations; start distance r_ref: the median
/// of ‖x(0) − target‖_P.
struct ShapingConfig {
  double max_speed_factor = 1.5;     ///< max_speed = factor × v_ref; 0 = no speed limit; > onset_factor otherwise
  double onset_factor = 1.0;         ///< speed_onset = factor × v_ref: the learned speed is kept up to there; > 0
  double min_rate_factor = 4.0;      ///< min_rate = factor / T_ref [1/s]; 0 = no speed floor (4: every HelloWorld test
                                     ///< reproduction arrives within 2 T; 8 raised Vrmse 4 %, 0 left 3 of 21 short)
  double rate_radius_factor = 0.2;   ///< rate_radius = factor × r_ref; > 0 when min_rate_factor > 0
  double approach_rate_factor = 0.0; ///< approach_rate = factor / T_ref [1/s]; 0 = no approach term (measured: 1 raised
                                     ///< HelloWorld test Vrmse 6 % and SEA 8 % with no arrival gained; ≥ 2.3 guarantees
                                     ///< 1 % of the start distance in 2 T_ref from anywhere the speed limit allows; 2.3:
                                     ///< LAIR split 4/2 22 of 22 test reproductions arrive instead of 20, at +36 % test
                                     ///< Vrmse, +11 % SEA; HelloWorld +17 % / +19 %: docs/results_datasets.md)
  /// Arrival calibration (issue item "every reproduction reaches the target in bounded time"): after each fit, the
  /// reproduction (RK4, the demo's mean step) from every training demo's start must come within max(1 mm, 1 % of
  /// that demo's path length) of the target within arrival_horizon × that demo's duration. A model whose demos all
  /// arrive is left as it is. Otherwise, for the speed floor as configured and raised ×2, ×4, .. (at most
  /// max_floor_multiple times), the smallest approach rate that makes every one arrive (a ladder ×√2 from
  /// approach_min_factor/T_ref to max_approach_factor/T_ref, refined by bisection); of these the shaping whose executed
  /// field is closest to the training demos' velocities (Vrmse) is kept. Only the motions that need it pay for it
  /// (a global approach_rate_factor 2.3 cost every HelloWorld letter 17 % Vrmse).
  double arrival_horizon = 2.0;      ///< in demo durations; 0 = no calibration; else > 0
  double approach_min_factor = 0.25; ///< the first rung of the approach ladder [1/T_ref]; > 0
  double max_approach_factor = 16.0; ///< the last rung [1/T_ref]; ≥ approach_min_factor
  double max_floor_multiple = 4.0;   ///< the speed floor is raised at most this many times; ≥ 1 (1: never)
  double fragment_fraction = 0.25;   ///< a training demo whose path is shorter than this × the median path (a fragment)
                                     ///< must arrive within arrival_horizon × max(its duration, T_ref); in [0, 1)
};

/// What the arrival calibration did to one model (ShapingConfig::arrival_horizon).
struct ArrivalCalibration {
  int demos = 0;                  ///< training demos checked (0: calibration off or nothing to check)
  int reached_before = 0;         ///< of which arrived in time with the configured shaping
  int reached = 0;                ///< of which arrive in time with the returned shaping
  double approach_factor = 0.0;   ///< approach rate × T_ref of the returned shaping (= the configured factor if unchanged)
  double floor_factor = 0.0;      ///< speed floor rate × T_ref of the returned shaping
  bool raised = false;            ///< the shaping was changed (approach term and/or speed floor raised)
  std::string note() const;       ///< one line for tables and logs ("" when nothing was checked)
};

/// The arrival check and calibration train_motion applies to every fitted model: `model.shaping` (default_shaping
/// output) is raised in its speed floor and approach rate as ShapingConfig::arrival_horizon describes. `prepared`: the demos the
/// model was fitted to (original units, prepare_demos output). Throws Error for invalid factors (naming the field).
ArrivalCalibration calibrate_arrival(DsModel& model, const DemoSet& prepared, const ShapingConfig& config);

/// The shaping `train_motion` gives a model trained on `prepared` (prepare_demos output, original units) with
/// Lyapunov matrix P (empty = I) and target. Throws Error if the factors are invalid (naming the field and value).
VelocityShaping default_shaping(const DemoSet& prepared, const Eigen::VectorXd& target, const Eigen::MatrixXd& P,
                                const ShapingConfig& config);

/// How train_motion chooses K (and, given several stability_candidates, the stability mode) when TrainConfig::k == 0.
enum class Selection {
  CrossValidation,  ///< the error on demonstrations left out of the fit: every candidate is also fitted without each
                    ///< fold of demos (leave one demo out, or max_folds folds) and scored on the demos it did not
                    ///< see; needs ≥ 2 demos (1 demo: BIC instead, said in ModelSelection::note)
  Bic               ///< BIC of the EM mixture over [x; ẋ] (seed report eq. 11). Measured: it always picks the cap
                    ///< (the samples of a demo are not independent, so log T under-penalises)
};
const char* to_string(Selection s);
/// "cv" / "cross-validation", "bic"; throws Error otherwise.
Selection parse_selection(const std::string& name);

/// What the selection criterion measures on the held-out demos.
enum class SelectionCriterion {
  Vrmse,  ///< pooled velocity RMSE of the executed field (shaping included) [unit/s]
  Sea     ///< mean swept error area of the reproductions [unit²]
};

/// One candidate (K, stability mode) of a selection: its fit on all training demos is the model returned if chosen.
struct Candidate {
  int k = 0;
  StabilityMode stability = StabilityMode::Constraint;
  double criterion = 0.0;         ///< the minimised figure: held-out Vrmse or SEA (cross-validation), or BIC
  double heldout_vrmse = 0.0;     ///< cross-validation: pooled velocity RMSE on the held-out demos [unit/s]
  double heldout_sea = 0.0;       ///< cross-validation: mean swept error area per held-out demo [unit²]
  int heldout_reached = 0;        ///< cross-validation: held-out reproductions that reached the target in time
  double train_cost = 0.0;        ///< SEDS cost J of the fit on all training demos
  double train_vrmse = 0.0;       ///< cross-validation: that fit's Vrmse on the demos it was fitted to [unit/s]; a
                                  ///< candidate whose full fit does worse there than its fold fits on unseen demos
                                  ///< (train_vrmse > 1.25 × heldout_vrmse, and by more than 10 % of the demos' RMS
                                  ///< speed) landed in a poor local minimum: not chosen
  double seconds = 0.0;           ///< wall-clock time of this candidate's fits (all folds and the full fit) [s]
  std::string status;             ///< status of the full fit (to_string(TrainStatus)), or the error
  bool ok = false;                ///< the full fit gave a model (and, for cross-validation, every fold did)
};

/// The selection curve of a train_motion call.
struct ModelSelection {
  Selection method = Selection::CrossValidation;
  SelectionCriterion criterion = SelectionCriterion::Vrmse;
  int folds = 0;                  ///< cross-validation folds (0 for BIC)
  std::vector<Candidate> candidates;  ///< by stability mode, then K
  int chosen = -1;                ///< index into candidates of the model returned
  std::string note;               ///< what was done differently (e.g. "1 demo: BIC instead of cross-validation")
  bool empty() const { return candidates.empty(); }
};

/// Everything `train_motion` needs besides the demonstrations.
struct TrainConfig {
  PreprocessOptions preprocess;   ///< preprocessing (preprocess.hpp): velocities, trimming, resampling, target, scale
  SedsOptions seds;               ///< optimiser options (objective, stability, solver, iterations, restarts)
  int k = 0;                      ///< number of Gaussians; 0 = choose (selection) over [k_min, k_max]
  int k_min = 1;                  ///< selection range, lower end, ≥ 1
  int k_max = 8;                  ///< selection range, upper end (clipped to what the data support), ≥ k_min
  Selection selection = Selection::CrossValidation;  ///< how K is chosen when k == 0
  SelectionCriterion criterion = SelectionCriterion::Vrmse;  ///< cross-validation's figure
  double selection_tolerance = 0.03;  ///< parsimony: the smallest K whose criterion is within (1 + tol) × the best
                                  ///< wins (per stability mode; modes then compete on the criterion alone), ≥ 0
  std::vector<StabilityMode> stability_candidates;  ///< with k == 0, the modes to choose among as well; empty = only
                                  ///< seds.stability (with k > 0 the first one is used, else seds.stability)
  int max_folds = 4;              ///< cross-validation folds at most (demos are dealt round-robin), ≥ 2
  int threads = 0;                ///< candidate fits run in parallel on this many threads; 0 = the machine's cores
  int max_training_points = 2000; ///< fit on at most this many samples (every n-th of each demo, the last kept);
                                  ///< 0 = all. The metrics always use every sample.
  int em_restarts = 3;            ///< k-means restarts of the EM initialisation, ≥ 1
  double em_tolerance = 1e-5;     ///< EM stops when the mean log-likelihood changes less [nats/point] (EmOptions::tol)
  unsigned seed = 1;              ///< seeds k-means/EM and SEDS (overrides seds.seed)
  ShapingConfig shaping;          ///< the trained model's speed floor and speed limit (default_shaping)
};

/// What `train_motion` produced.
struct TrainOutcome {
  SedsResult result;              ///< the SEDS result (model, status, evaluations, margin, ...)
  TrainingSet training;           ///< the normalised training data that was fitted (preprocess(), with the
                                  ///< subsampling that max_training_points asked for)
  DemoSet prepared;               ///< prepare_demos(): the demos after preprocessing, original units, with the
                                  ///< estimated velocities in Demo::vel (what metrics compare the model with)
  ModelSelection selection;       ///< the selection curve when K was chosen (empty when k was given)
  int k = 0;                      ///< the K used
  double em_seconds = 0.0;        ///< wall-clock time of the chosen fit's k-means + EM [s]
  int em_iterations = 0;          ///< EM iterations of the chosen fit
  ArrivalCalibration arrival;     ///< the arrival calibration of the returned model's shaping
  double selection_seconds = 0.0; ///< wall-clock time of the selection (all candidates, all folds, in parallel) [s]
  double seconds = 0.0;           ///< wall-clock time of the whole call (preprocessing + selection + EM + SEDS) [s]
};

/// Trains a SEDS model on one motion: preprocess() → (K, mode) fixed or chosen (selection) → EM → train_seds().
/// With a selection, every candidate's fit on all demos is kept and the chosen one is returned (not refitted).
/// Throws Error on bad data or options (naming the demo / option); an optimisation that fails is reported in
/// result.status, not thrown. A model that train_seds returns is used as is: it must validate (ds.hpp), else the
/// status is Failed. Deterministic for a given seed, whatever the number of threads. The progress callback may be
/// called from several threads, one call at a time; returning false stops every fit.
TrainOutcome train_motion(const DemoSet& demos, const TrainConfig& config, const ProgressCallback& progress = {});

/// Demos that were not trained on (e.g. a protocol's test demos), prepared like the training demos: the same
/// options with the target fixed to `target` (the model's), so velocities and shifts match. Original units.
DemoSet prepare_like_training(const DemoSet& demos, const TrainConfig& config, const Eigen::VectorXd& target);

/// The named figures stored in a model file's `metrics` map (model_io.hpp) from a metrics report:
/// vrmse, vrmse_per_dim, direction_error, swept_area, dtw, dtw_per_length, frechet, final_error,
/// time_to_converge, converged (0/1), stability_margin, demos.
std::map<std::string, double> metrics_map(const MetricsReport& report);

/// A model file of a training run: the model, TrainingInfo (K, seed, objective, stability, solver, the
/// preprocessing record and the options below) and, if given, the metrics on the training demos.
/// `options` adds free-form settings (e.g. the data files) to those train_motion used.
ModelFile model_file(const TrainOutcome& outcome, const TrainConfig& config, const MetricsReport* metrics = nullptr,
                     const std::map<std::string, std::string>& options = {});

/// The selection curve as a Markdown table (one row per candidate, the chosen one marked ◀), with a sentence saying
/// the method, folds and criterion; `units` is the demos' length unit. "" when nothing was selected.
std::string selection_markdown(const ModelSelection& selection, const std::string& units);
/// The curve on one line: "K=1 2.31, K=2 1.95 ◀, ..." (criterion values; stability mode named when several).
std::string selection_line(const ModelSelection& selection);

/// The metrics table printed by `pbd train` and `pbd eval` (Markdown): one row per demo and the overall row
/// (MetricsReport::mean), in the demos' unit.
std::string metrics_markdown(const MetricsReport& report, const DemoSet& demos, const std::string& units);

// ------------------------------------------------------------------------------------------------------
// Benchmarks over a folder of motions

/// Where the motions come from.
enum class BenchDataset {
  Lasa,        ///< LASA Handwriting .mat files in the user's folder (never shipped)
  Csv,         ///< a folder of CSV files, one motion per file
  Lair,        ///< CSV folder of the LAIR dataset (px): shift each demo to the goal, Savitzky–Golay velocities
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
/// One line describing preprocessing options (velocity method, trim, resampling, target, shift, scale), for
/// table headers and model files.
std::string describe(const PreprocessOptions& p);

/// A benchmark run.
struct BenchOptions {
  BenchDataset dataset = BenchDataset::Csv;  ///< kind of folder
  std::string data_dir;           ///< the folder with the motion files
  std::vector<std::string> shapes;  ///< motions to run (file stems); empty = every motion in the folder
  BenchProtocol protocol;         ///< train/test split
  TrainConfig train;              ///< training options (with_dataset_defaults may adapt train.preprocess)
  bool dataset_defaults = true;   ///< apply with_dataset_defaults() in run_bench
  MetricsOptions metrics;         ///< how the models are evaluated (reach tolerance and horizon, ...)
};

/// One motion's line in the tables.
struct BenchRow {
  std::string motion;             ///< file stem
  std::string units;              ///< length unit of the figures
  int k = 0;                      ///< K used
  int n_train = 0;                ///< demos trained on
  int n_test = 0;                 ///< demos evaluated on (= n_train for "all")
  DemoMetrics train;              ///< MetricsReport::mean on the training demos (after preprocessing)
  DemoMetrics test;               ///< the same on the test demos (= train for "all")
  double seconds = 0.0;           ///< training time (preprocessing + EM + SEDS) [s]
  double em_seconds = 0.0;        ///< of which k-means + EM initialisation and K selection [s]
  double seds_seconds = 0.0;      ///< of which the SEDS optimiser (train_seds) [s]
  int evaluations = 0;            ///< cost evaluations of the optimiser
  int reached = 0;                ///< test demos whose reproduction reached the target in time (MetricsReport::reached)
  ArrivalCalibration arrival;     ///< what the arrival calibration did to the model's shaping (on its training demos)
  ModelSelection selection;       ///< how K was chosen (empty when given)
  double stability_margin = 0.0;  ///< ds.hpp stability_margin: max_k λ_max(A_k + A_kᵀ) or of A_kᵀP + P A_k (< 0: stable)
  std::string solver;             ///< the solver that ran (e.g. "ipopt" when Solver::Auto chose it)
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

/// Sets the dataset kind's preprocessing defaults in options.train.preprocess (callers that let users override
/// them apply this first, then the overrides, and clear dataset_defaults). LAIR (integer pixels, demos end only
/// near a common point): shift_to_target, end_tolerance 0 (no check), Savitzky–Golay velocities (window 15,
/// order 3) with smoothed positions. The other kinds: unchanged.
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
