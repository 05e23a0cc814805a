// The `trainer` component: a thin DDS adapter over pbd::trainer::TrainerCore.
//   demos/processed (latest per dataset) + trainer/request → models/ds (latched, keyed by name; only verified models)
//   + the model file in model_dir; trainer/progress several times a second from the core's reporter thread.
// The solve runs on the core's worker thread, never on the component's executor: requests, cancels and progress stay
// responsive. The core's sinks only post to the executor, which writes. A request whose dataset has no training set
// yet waits for it. Requests are journaled in journal_dir: a restarted trainer serves an unfinished request again.
#include <pbd/component.hpp>
#include <pbd/lab/conversions.hpp>
#include <pbd/trainer/trainer.hpp>

#include <map>
#include <memory>
#include <vector>

namespace pbd::trainer {

struct TrainerParams {
  std::string objective = "mse";
  std::string solver = "auto";
  std::string stability = "parametrised";
  int64_t k = 0;
  int64_t k_max = 5;
  int64_t max_iterations = 400;
  int64_t seed = 1;
  int64_t threads = 1;
  int64_t max_training_points = 1500;
  std::string model_dir;
  std::string journal_dir;
  double progress_period_s = 0.2;
  bool verify_reach = true;
};

class TrainerComponent : public pbd::ComponentWith<TrainerParams> {
public:
  static void declare(pbd::Declare<TrainerComponent>& d) {
    d.type("trainer", "Trains a stable SEDS model from a training set on request, off the component's executor; "
                      "progress several times a second, cancel, durable requests; publishes only verified models")
        .choice("objective", &Params::objective, {"likelihood", "mse"}, "default cost of requests that name none")
        .param("solver", &Params::solver, "default optimiser (\"auto\", \"ipopt\", \"nlopt:slsqp\", ...)")
        .choice("stability", &Params::stability, {"constraint", "parametrised", "lyapunov"}, "default stability mode")
        .param("k", &Params::k, "1", 0.0, 50.0, "default number of Gaussians (0: chosen by cross-validation up to k_max)")
        .param("k_max", &Params::k_max, "1", 1.0, 50.0, "largest K tried when choosing")
        .param("max_iterations", &Params::max_iterations, "1", 1.0, 1e6, "default optimiser iteration cap")
        .param("seed", &Params::seed, "1", 1.0, 4e9, "default seed")
        .param("threads", &Params::threads, "1", 0.0, 64.0, "candidate fits in parallel (0: every core)")
        .param("max_training_points", &Params::max_training_points, "samples", 10.0, 1e6, "fit on at most this many samples")
        .param("model_dir", &Params::model_dir, "model files are written here (<model_dir>/<name>.yaml); empty: none")
        .param("journal_dir", &Params::journal_dir, "durable requests (served again after a restart); empty: not durable")
        .param("progress_period_s", &Params::progress_period_s, "s", 0.01, 1.0, "progress report period")
        .param("verify_reach", &Params::verify_reach, "publish only if every training demo's reproduction reaches the target")
        .read("processed", &TrainerComponent::sets_in_, "demos/processed", pbd::QosSpec::latched(), "training sets")
        .read("request", &TrainerComponent::request_in_, "trainer/request", pbd::QosSpec::latched(),
              "what to train (a request with cancel = true cancels it); latched: a trainer that starts later serves it")
        .write("model", &TrainerComponent::model_out_, "models/ds", pbd::QosSpec::latched(), "verified models (key: name)")
        .write("progress", &TrainerComponent::progress_out_, "trainer/progress", pbd::QosSpec::event(),
               "iteration, cost, constraint violation, elapsed, phase");
  }

  void on_configure() override {
    sets_in_.on_sample([this](const pbd::msg::TrainingSet& m, const pbd::SampleInfo&) {
      sets_[m.dataset()] = m;
      auto it = waiting_.find(m.dataset());
      if (it == waiting_.end()) return;
      std::vector<pbd::msg::TrainRequest> reqs = std::move(it->second);
      waiting_.erase(it);
      for (const auto& r : reqs) submit(r);
    });
    request_in_.on_sample([this](const pbd::msg::TrainRequest& m, const pbd::SampleInfo&) {
      if (m.cancel()) {
        const bool ok = core_ && core_->cancel(m.request_id());
        for (auto& w : waiting_) {
          auto& v = w.second;
          for (auto i = v.begin(); i != v.end();)
            i = i->request_id() == m.request_id() ? v.erase(i) : i + 1;
        }
        log().info("cancel " + m.request_id() + (ok ? "" : ": not queued or running"));
        return;
      }
      if (!sets_.count(m.dataset())) {
        log().info("request " + m.request_id() + " waits for the training set of " + m.dataset());
        waiting_[m.dataset()].push_back(m);
        return;
      }
      submit(m);
    });
  }

  void on_activate() override {
    const Params& p = params();
    TrainerConfig c;
    TrainRequest defaults;   // the composition's defaults, parsed like a request (names checked there)
    defaults.objective = p.objective;
    defaults.solver = p.solver;
    defaults.k = static_cast<uint32_t>(p.k);
    defaults.k_max = static_cast<uint32_t>(p.k_max);
    defaults.max_iterations = static_cast<uint32_t>(p.max_iterations);
    defaults.seed = static_cast<uint64_t>(p.seed);
    defaults.options = {{"stability", p.stability}};
    c.defaults = resolve(defaults, pbd::seds::TrainConfig{});
    c.defaults.k = static_cast<int>(p.k);
    c.defaults.threads = static_cast<int>(p.threads);
    c.defaults.max_training_points = static_cast<int>(p.max_training_points);
    c.model_dir = p.model_dir;
    c.journal_dir = p.journal_dir;
    c.progress_period_s = p.progress_period_s;
    c.verify_reach = p.verify_reach;
    core_ = std::make_unique<TrainerCore>(
        c,
        [this](const Progress& pr) {
          ctx().post([this, pr] {
            pbd::lab::to_msg(pr, clock().now_ns(), progress_);
            progress_out_.write(progress_);
          });
        },
        [this](const JobResult& r) { ctx().post([this, r] { on_result(r); }); });
    for (const std::string& id : core_->recover()) log().info("request " + id + " journaled before a restart: served again");
  }

  void on_deactivate() override { core_.reset(); }   // stops a running solve; its request stays journaled

private:
  void submit(const pbd::msg::TrainRequest& m) {
    if (!core_) return;
    TrainRequest r = pbd::lab::from_msg(m);
    if (r.model_name.empty()) r.model_name = r.dataset;
    datasets_[r.request_id] = r.dataset;
    pbd::seds::DemoSet demos;
    try {
      demos = pbd::preprocessor::to_demo_set(pbd::lab::from_msg(sets_.at(m.dataset())));
    } catch (const std::exception& e) {
      log().warn("request " + r.request_id + " refused: training set of " + r.dataset + ": " + e.what());
      return;
    }
    const SubmitResult s = core_->submit(r, demos);
    (s.accepted ? log().info("request " + r.request_id + " accepted: " + s.message)
                : log().warn("request " + r.request_id + " refused: " + s.message));
  }

  void on_result(const JobResult& r) {
    if (!r.publishable) {
      log().warn("request " + r.request_id + " (" + to_string(r.phase) + "): not published: " + r.message);
      return;
    }
    const auto it = datasets_.find(r.request_id);
    const std::string dataset = it != datasets_.end() ? it->second : std::string();
    const pbd::WriteResult w = model_out_.write(pbd::lab::to_msg(r.model, dataset, clock().now_ns()));
    log().info("model " + r.model.model.name + " (K = " + std::to_string(r.model.model.k()) + ", " +
               std::to_string(r.seconds).substr(0, 5) + " s) published (" + pbd::to_string(w) + ")" +
               (r.model_path.empty() ? std::string() : ", file " + r.model_path) + (r.from_journal ? " [from the journal]" : ""));
  }

  pbd::Input<pbd::msg::TrainingSet> sets_in_;
  pbd::Input<pbd::msg::TrainRequest> request_in_;
  pbd::Output<pbd::msg::DsModel> model_out_;
  pbd::Output<pbd::msg::TrainProgress> progress_out_;
  pbd::msg::TrainProgress progress_;
  std::map<std::string, pbd::msg::TrainingSet> sets_;
  std::map<std::string, std::vector<pbd::msg::TrainRequest>> waiting_;
  std::map<std::string, std::string> datasets_;
  std::unique_ptr<TrainerCore> core_;
};

}  // namespace pbd::trainer

PBD_REGISTER_COMPONENT(pbd::trainer::TrainerComponent)
