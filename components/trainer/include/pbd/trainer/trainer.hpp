// pbd::trainer — the DDS-free logic of the trainer: train requests run one at a time on the core's own worker thread
// (never the caller's), with progress reports several times a second, cancel, durable identified requests, and a
// verification that decides whether a model may be published.
//
//   TrainerCore core(config, on_progress, on_result);   // throws std::invalid_argument naming a bad parameter
//   core.recover();                                     // requests journaled before a restart run again
//   SubmitResult s = core.submit(request, training_set);// trainer/request + the matching demos/processed sample
//   core.cancel(request_id);
//
// Threads: submit/cancel/status return at once (they only queue, flag and read under a mutex). The worker runs the
// learning core's train_motion (pbd::seds, bench.hpp: preprocess → K chosen or fixed → EM → SEDS); a reporter thread
// emits a Progress for the running job every progress_period_s from the latest snapshot (so reports keep coming while
// EM or K selection give no iteration callbacks) and on every phase change. on_progress / on_result are called from
// those threads, one call at a time (never concurrently with each other); they must not call back into the core.
//
// Requests are durable (journal_dir set): a submitted request and its training set are written to
// <journal_dir>/<request_id>.request / .csv before it is queued, and <request_id>.done (phase, message, model file)
// when it ends. recover() re-queues every request without a .done, so a trainer restarted mid-solve serves the
// request again; submitting an id that is already done gives its stored outcome again (no second training).
//
// Publishable (JobResult::publishable) only when the fit returned a model, the model is provably stable (stability
// margin recomputed < 0, at most −min_stability_margin), it round-trips through the model file format (which refuses
// unstable models on load), and (verify_reach) every training demonstration's reproduction reaches the target
// (pbd::seds metrics: reach within reach_horizon demo durations). The model file is written to
// <model_dir>/<model_name>.yaml (temporary file + rename) before on_result is called.
#pragma once

#include <pbd/seds/bench.hpp>
#include <pbd/seds/model_io.hpp>
#include <pbd/seds/types.hpp>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace pbd::trainer {

/// The trainer/request sample (the IDL TrainRequest, 1:1). Zero / empty fields take the composition's defaults.
struct TrainRequest {
  std::string request_id;            ///< non-empty, [A-Za-z0-9_.-] only (it names journal files)
  std::string dataset;
  std::string model_name;            ///< empty: the dataset name
  std::string objective;             ///< "likelihood" / "mse"; empty: default
  std::string solver;                ///< pbd::seds solver name ("nlopt:slsqp", "ipopt", "auto"); empty: default
  uint32_t k = 0;                    ///< 0: choose up to k_max
  uint32_t k_max = 0;                ///< 0: default
  uint32_t max_iterations = 0;       ///< 0: default
  double tolerance = 0;              ///< 0: default
  double stability_margin = 0;       ///< δ; 0: default
  uint64_t seed = 0;                 ///< 0: default
  std::vector<std::pair<std::string, std::string>> options;   ///< "stability" = constraint|parametrised|lyapunov
  int64_t stamp_ns = 0;
};

enum class Phase { Queued, Initialising, Optimising, Done, Failed, Cancelled };
const char* to_string(Phase p);

/// A trainer/progress sample (the IDL TrainProgress, 1:1).
struct Progress {
  std::string request_id;
  std::string model_name;
  Phase phase = Phase::Queued;
  uint32_t k = 0;                    ///< K of the fit (0 while K is being chosen)
  uint32_t iteration = 0;            ///< the solver's iteration (NLopt: evaluation) of the latest report
  uint32_t max_iterations = 0;
  double cost = 0;
  double constraint_violation = 0;
  double elapsed_s = 0;              ///< since the job started [s]
  std::string message;
};

/// What a job produced.
struct JobResult {
  std::string request_id;
  Phase phase = Phase::Failed;       ///< Done, Failed or Cancelled
  bool publishable = false;          ///< verified: publish `model` on models/ds
  std::string message;               ///< what happened / why not publishable
  pbd::seds::ModelFile model;        ///< the trained model (k() == 0 if none)
  std::string model_path;            ///< the model file written ("" if none)
  double seconds = 0;                ///< wall time of the job [s]
  bool from_journal = false;         ///< an outcome stored before (a repeated id), not a new training
};

/// Parameters (the component's, 1:1): the defaults of every request field, and the checks.
struct TrainerConfig {
  pbd::seds::TrainConfig defaults;   ///< objective, stability, solver, K range, iterations, seed, shaping, threads
  std::string model_dir;             ///< model files go here; empty = not written
  std::string journal_dir;           ///< durable requests; empty = not durable
  double progress_period_s = 0.2;    ///< reporter period [s], in (0, 1]: several reports a second
  double min_stability_margin = 0.0; ///< publishable only if the margin ≤ −this, ≥ 0
  bool verify_reach = true;          ///< every training demo's reproduction must reach the target
  size_t max_queue = 16;             ///< queued requests at most, ≥ 1
};
/// Throws std::invalid_argument naming the field, its value and the limit.
void validate(const TrainerConfig& config);

/// The request's TrainConfig: `defaults` with every non-zero / non-empty request field applied. Throws
/// std::invalid_argument naming the request field (unknown objective, solver or stability, bad option value).
pbd::seds::TrainConfig resolve(const TrainRequest& request, const pbd::seds::TrainConfig& defaults);

struct SubmitResult {
  bool accepted = false;
  std::string message;
};

/// How a job trains (the learning core's train_motion by default; tests inject their own).
using TrainFunction = std::function<pbd::seds::TrainOutcome(const pbd::seds::DemoSet&, const pbd::seds::TrainConfig&,
                                                            const pbd::seds::ProgressCallback&)>;

class TrainerCore {
public:
  using ProgressSink = std::function<void(const Progress&)>;
  using ResultSink = std::function<void(const JobResult&)>;

  TrainerCore(TrainerConfig config, ProgressSink on_progress, ResultSink on_result, TrainFunction train = {});
  /// Stops the running job (at its next iteration), drops the queue and joins the threads. A job stopped this way
  /// is neither reported nor journaled as finished: its request stays in the journal for recover().
  ~TrainerCore();
  TrainerCore(const TrainerCore&) = delete;
  TrainerCore& operator=(const TrainerCore&) = delete;

  /// Queues a request on its training set (demos in original units, e.g. pbd::preprocessor::to_demo_set of the
  /// demos/processed sample; their velocities are used as recorded). Refused (not thrown) for a bad or duplicate
  /// running/queued id, bad fields, an empty set, a full queue. An id already done: its stored outcome is delivered
  /// again through on_result (from_journal) and the submit is accepted.
  SubmitResult submit(const TrainRequest& request, const pbd::seds::DemoSet& demos);
  /// Cancels a queued or running request; false if unknown or finished. A running fit stops at its next iteration.
  bool cancel(const std::string& request_id);
  /// Re-queues the journaled requests that did not finish; returns their ids.
  std::vector<std::string> recover();
  /// The latest progress of a request (phase Done/Failed/Cancelled once finished); false if unknown.
  bool status(const std::string& request_id, Progress& out) const;
  /// Blocks until no job is queued or running (for tests and an orderly shutdown).
  void wait_idle();

private:
  struct Job {
    TrainRequest request;
    pbd::seds::TrainConfig config;
    pbd::seds::DemoSet demos;
    std::shared_ptr<std::atomic<bool>> cancel = std::make_shared<std::atomic<bool>>(false);
  };
  void worker();
  void reporter();
  void run(Job& job);
  void emit(const Progress& p);
  void deliver(const JobResult& r);
  void journal_request(const Job& job);
  void journal_done(const JobResult& r);
  SubmitResult enqueue(Job job, bool journal);

  TrainerConfig cfg_;
  ProgressSink on_progress_;
  ResultSink on_result_;
  TrainFunction train_;
  mutable std::mutex mu_;
  std::mutex sink_mu_;                // one sink call at a time
  std::condition_variable cv_;        // queue / idle / reporter wake-ups
  std::deque<Job> queue_;
  bool running_ = false;
  std::string running_id_;
  std::shared_ptr<std::atomic<bool>> running_cancel_;
  Progress latest_;                   // the running job's latest snapshot
  double job_start_ = 0;              // steady clock [s]
  std::map<std::string, Progress> finished_;
  bool quit_ = false;
  std::thread worker_, reporter_;
};

}  // namespace pbd::trainer
