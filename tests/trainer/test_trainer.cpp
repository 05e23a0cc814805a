// Tests of pbd::trainer::TrainerCore: a real fit off the caller's thread with ordered progress and a verified,
// written model; progress while the solver is silent, status and cancel while it runs (an injected train function
// that only stops when cancelled); durable requests served again after a restart; refusals; verification.
#include "pbd/trainer/trainer.hpp"

#include <pbd/seds/ds.hpp>
#include <pbd/seds/model_io.hpp>
#include <pbd/seds/synthetic.hpp>

#include <gtest/gtest.h>

#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <thread>
#include <unistd.h>
#include <vector>

using namespace pbd::trainer;
namespace fs = std::filesystem;

namespace {

// Folders made by the tests, removed when the executable ends.
struct Cleanup {
  std::vector<fs::path> dirs;
  ~Cleanup() {
    std::error_code ec;
    for (const fs::path& d : dirs) fs::remove_all(d, ec);
  }
};
Cleanup& cleanup() {
  static Cleanup c;
  return c;
}

fs::path temp_dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("pbd_trainer_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  cleanup().dirs.push_back(p);
  return p;
}

// Three 3-D demos of a stable linear system ending at a target, with exact velocities (as the preprocessor gives).
pbd::seds::DemoSet demos() {
  pbd::seds::SyntheticOptions o;
  o.shape = pbd::seds::SyntheticShape::Linear;
  o.dim = 3;
  o.n_demos = 3;
  o.points = 80;
  o.linear_duration = 4.0;
  o.units_scale = 0.2;
  o.target = (Eigen::VectorXd(3) << 0.5, 0.1, 0.3).finished();
  o.seed = 3;
  pbd::seds::DemoSet s = pbd::seds::make_synthetic_demos(o);
  s.name = "lin";
  return s;
}

TrainerConfig small_config() {
  TrainerConfig c;
  c.defaults.k = 2;
  c.defaults.threads = 1;
  c.defaults.em_restarts = 1;
  c.defaults.seds.max_iterations = 200;
  c.progress_period_s = 0.05;
  return c;
}

// Collects what the sinks receive; wait() blocks until a predicate over it holds.
struct Sink {
  std::mutex mu;
  std::condition_variable cv;
  std::vector<Progress> progress;
  std::vector<JobResult> results;
  std::vector<std::thread::id> threads;
  TrainerCore::ProgressSink progress_sink() {
    return [this](const Progress& p) {
      std::lock_guard<std::mutex> lk(mu);
      progress.push_back(p);
      threads.push_back(std::this_thread::get_id());
      cv.notify_all();
    };
  }
  TrainerCore::ResultSink result_sink() {
    return [this](const JobResult& r) {
      std::lock_guard<std::mutex> lk(mu);
      results.push_back(r);
      cv.notify_all();
    };
  }
  template <class P>
  void wait(P pred) {
    std::unique_lock<std::mutex> lk(mu);
    cv.wait(lk, [&] { return pred(); });
  }
};

// A train function that reports nothing and runs until cancelled (it polls the progress callback).
struct Endless {
  std::mutex mu;
  std::condition_variable cv;
  bool entered = false;
  int calls = 0;
  std::thread::id thread;
  TrainFunction fn() {
    return [this](const pbd::seds::DemoSet&, const pbd::seds::TrainConfig&, const pbd::seds::ProgressCallback& cb) {
      {
        std::lock_guard<std::mutex> lk(mu);
        entered = true;
        ++calls;
        thread = std::this_thread::get_id();
      }
      cv.notify_all();
      pbd::seds::TrainOutcome out;
      pbd::seds::SedsProgress sp;
      for (;;) {
        std::unique_lock<std::mutex> lk(mu);
        cv.wait_for(lk, std::chrono::milliseconds(5));   // polling interval of the fake, not a synchronisation
        lk.unlock();
        sp.iteration = 7;   // as if the solver were at iteration 7
        sp.cost = 1.5;
        if (!cb(sp)) break;
      }
      out.result.status = pbd::seds::TrainStatus::Cancelled;
      out.result.iterations = 7;
      return out;
    };
  }
  void wait_entered() {
    std::unique_lock<std::mutex> lk(mu);
    cv.wait(lk, [&] { return entered; });
  }
};

TrainRequest request(const std::string& id) {
  TrainRequest r;
  r.request_id = id;
  r.dataset = "lin";
  r.model_name = "lin_model";
  return r;
}

}  // namespace

TEST(Trainer, ResolveAppliesRequestFieldsOverDefaults) {
  pbd::seds::TrainConfig d;
  TrainRequest r = request("r1");
  r.objective = "mse";
  r.solver = "nlopt:slsqp";
  r.k = 3;
  r.max_iterations = 77;
  r.tolerance = 1e-4;
  r.stability_margin = 1e-3;
  r.seed = 9;
  r.options = {{"stability", "constraint"}, {"restarts", "2"}};
  const pbd::seds::TrainConfig c = resolve(r, d);
  EXPECT_EQ(c.seds.objective, pbd::seds::Objective::Mse);
  EXPECT_EQ(c.seds.solver, pbd::seds::Solver::NloptSlsqp);
  EXPECT_EQ(c.k, 3);
  EXPECT_EQ(c.seds.max_iterations, 77);
  EXPECT_EQ(c.seds.tolerance, 1e-4);
  EXPECT_EQ(c.seds.margin, 1e-3);
  EXPECT_EQ(c.seed, 9u);
  EXPECT_EQ(c.seds.stability, pbd::seds::StabilityMode::Constraint);
  EXPECT_EQ(c.seds.restarts, 2);
  const pbd::seds::TrainConfig same = resolve(request("r2"), d);   // empty fields: the defaults
  EXPECT_EQ(same.k, d.k);
  EXPECT_EQ(same.seds.solver, d.seds.solver);
  TrainRequest b = request("r3");
  b.objective = "fast";
  try {
    resolve(b, d);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "train request field objective = 'fast': must be likelihood or mse");
  }
  b = request("r4");
  b.options = {{"colour", "red"}};
  EXPECT_THROW(resolve(b, d), std::invalid_argument);
  b.options = {{"restarts", "-1"}};
  EXPECT_THROW(resolve(b, d), std::invalid_argument);
}

TEST(Trainer, TrainsOffTheCallersThreadAndPublishesAVerifiedModel) {
  const fs::path dir = temp_dir("real");
  TrainerConfig cfg = small_config();
  cfg.model_dir = (dir / "models").string();
  Sink sink;
  TrainerCore core(cfg, sink.progress_sink(), sink.result_sink());
  const SubmitResult s = core.submit(request("job-1"), demos());
  ASSERT_TRUE(s.accepted) << s.message;
  core.wait_idle();
  sink.wait([&] { return !sink.results.empty(); });
  ASSERT_EQ(sink.results.size(), 1u);
  const JobResult& r = sink.results[0];
  EXPECT_EQ(r.phase, Phase::Done) << r.message;
  ASSERT_TRUE(r.publishable) << r.message;
  EXPECT_EQ(r.model.model.name, "lin_model");
  EXPECT_LT(pbd::seds::stability_margin(r.model.model), 0.0);
  ASSERT_EQ(r.model_path, (dir / "models" / "lin_model.yaml").string());
  const pbd::seds::ModelFile loaded = pbd::seds::load_model(r.model_path);
  EXPECT_EQ(loaded.model.k(), 2);
  EXPECT_EQ(loaded.training.options.at("request_id"), "job-1");
  // the model moves every training start to the target
  pbd::seds::DsEvaluator ds(loaded.model);
  pbd::seds::ReproduceOptions ro;
  ro.max_time = 20;
  ro.tolerance = 1e-3;
  for (const auto& d : demos().demos) EXPECT_TRUE(pbd::seds::reproduce(ds, d.pos.col(0), ro).converged);
  // progress: initialising first, done last, every report from a thread other than this one
  std::lock_guard<std::mutex> lk(sink.mu);
  ASSERT_GE(sink.progress.size(), 2u);
  EXPECT_EQ(sink.progress.front().phase, Phase::Initialising);
  EXPECT_EQ(sink.progress.back().phase, Phase::Done);
  EXPECT_EQ(sink.progress.back().k, 2u);
  EXPECT_EQ(sink.progress.back().request_id, "job-1");
  for (size_t i = 1; i < sink.progress.size(); ++i)
    EXPECT_GE(sink.progress[i].elapsed_s, sink.progress[i - 1].elapsed_s);
  for (const auto& t : sink.threads) EXPECT_NE(t, std::this_thread::get_id());
  Progress st;
  ASSERT_TRUE(core.status("job-1", st));
  EXPECT_EQ(st.phase, Phase::Done);
}

TEST(Trainer, ReportsProgressWhileTheSolverIsSilentAndCancels) {
  Sink sink;
  Endless fake;
  TrainerCore core(small_config(), sink.progress_sink(), sink.result_sink(), fake.fn());
  ASSERT_TRUE(core.submit(request("long"), demos()).accepted);
  ASSERT_TRUE(core.submit(request("next"), demos()).accepted);
  EXPECT_FALSE(core.submit(request("next"), demos()).accepted);   // already queued
  fake.wait_entered();
  // periodic reports from the reporter while the fit runs (the fake calls back every few ms, reports nothing itself)
  auto optimising = [&] {
    int n = 0;
    for (const Progress& p : sink.progress) n += p.request_id == "long" && p.phase == Phase::Optimising;
    return n;
  };
  sink.wait([&] { return optimising() >= 3; });
  Progress st;
  ASSERT_TRUE(core.status("long", st));   // answers at once while the fit runs
  EXPECT_EQ(st.phase, Phase::Optimising);
  EXPECT_EQ(st.iteration, 7u);
  ASSERT_TRUE(core.status("next", st));
  EXPECT_EQ(st.phase, Phase::Queued);
  EXPECT_TRUE(core.cancel("next"));   // a queued one
  EXPECT_TRUE(core.cancel("long"));   // the running one
  EXPECT_FALSE(core.cancel("unknown"));
  core.wait_idle();
  sink.wait([&] { return sink.results.size() == 2; });
  EXPECT_EQ(sink.results[0].request_id, "long");
  EXPECT_EQ(sink.results[0].phase, Phase::Cancelled);
  EXPECT_FALSE(sink.results[0].publishable);
  EXPECT_EQ(sink.results[1].request_id, "next");
  EXPECT_EQ(sink.results[1].phase, Phase::Cancelled);
  EXPECT_NE(fake.thread, std::this_thread::get_id());
  EXPECT_EQ(fake.calls, 1);   // the cancelled queued one never trained
  std::lock_guard<std::mutex> lk(sink.mu);
  double last = -1;
  for (const Progress& p : sink.progress)
    if (p.request_id == "long" && p.phase == Phase::Optimising) {
      EXPECT_GT(p.elapsed_s, last);   // fresh reports, not repeats
      EXPECT_EQ(p.iteration, 7u);
      last = p.elapsed_s;
    }
}

TEST(Trainer, ARequestStoppedByARestartIsServedAgainAndOnlyOnce) {
  const fs::path dir = temp_dir("durable");
  TrainerConfig cfg = small_config();
  cfg.journal_dir = (dir / "journal").string();
  cfg.model_dir = (dir / "models").string();
  Sink first;
  {
    Endless fake;
    TrainerCore core(cfg, first.progress_sink(), first.result_sink(), fake.fn());
    ASSERT_TRUE(core.submit(request("durable-1"), demos()).accepted);
    fake.wait_entered();
  }   // the trainer goes away mid-solve
  EXPECT_TRUE(first.results.empty());
  EXPECT_TRUE(fs::exists(dir / "journal" / "durable-1.request"));
  EXPECT_FALSE(fs::exists(dir / "journal" / "durable-1.done"));

  Sink second;
  {
    TrainerCore core(cfg, second.progress_sink(), second.result_sink());
    EXPECT_EQ(core.recover(), (std::vector<std::string>{"durable-1"}));
    core.wait_idle();
  }
  ASSERT_EQ(second.results.size(), 1u);
  EXPECT_EQ(second.results[0].request_id, "durable-1");
  EXPECT_EQ(second.results[0].phase, Phase::Done) << second.results[0].message;
  EXPECT_TRUE(second.results[0].publishable) << second.results[0].message;
  EXPECT_FALSE(second.results[0].from_journal);
  EXPECT_TRUE(fs::exists(dir / "journal" / "durable-1.done"));

  // a third trainer: nothing to recover; the same id again gives the stored outcome without training
  Sink third;
  Endless never;
  TrainerCore core(cfg, third.progress_sink(), third.result_sink(), never.fn());
  EXPECT_TRUE(core.recover().empty());
  ASSERT_TRUE(core.submit(request("durable-1"), demos()).accepted);
  ASSERT_EQ(third.results.size(), 1u);
  EXPECT_TRUE(third.results[0].from_journal);
  EXPECT_TRUE(third.results[0].publishable);
  EXPECT_EQ(third.results[0].model.model.k(), second.results[0].model.model.k());
  EXPECT_EQ(never.calls, 0);
}

TEST(Trainer, AModelThatDoesNotVerifyIsNotPublishable) {
  // the real fit, then made too slow to arrive (speed floor off) or unstable
  for (int variant = 0; variant < 2; ++variant) {
    Sink sink;
    TrainFunction spoil = [variant](const pbd::seds::DemoSet& d, const pbd::seds::TrainConfig& c,
                                    const pbd::seds::ProgressCallback& p) {
      pbd::seds::TrainOutcome out = pbd::seds::train_motion(d, c, p);
      for (auto& A : out.result.model.A)
        A = (variant == 0 ? -1e-3 : 1.0) * Eigen::MatrixXd::Identity(A.rows(), A.cols());
      out.result.model.shaping = {};
      return out;
    };
    TrainerCore core(small_config(), sink.progress_sink(), sink.result_sink(), spoil);
    ASSERT_TRUE(core.submit(request("bad"), demos()).accepted);
    core.wait_idle();
    ASSERT_EQ(sink.results.size(), 1u);
    EXPECT_EQ(sink.results[0].phase, Phase::Failed) << "TRAIN_DONE means published";
    EXPECT_FALSE(sink.results[0].publishable);
    EXPECT_NE(sink.results[0].message.find(variant == 0 ? "do not reach the target" : "stability margin"),
              std::string::npos)
        << sink.results[0].message;
  }
}

TEST(Trainer, RefusesBadSubmissionsAndParameters) {
  Sink sink;
  TrainerCore core(small_config(), sink.progress_sink(), sink.result_sink());
  SubmitResult s = core.submit(request("../x"), demos());
  EXPECT_FALSE(s.accepted);
  EXPECT_NE(s.message.find("request_id"), std::string::npos) << s.message;
  s = core.submit(request("empty"), pbd::seds::DemoSet{});
  EXPECT_FALSE(s.accepted);
  EXPECT_NE(s.message.find("empty"), std::string::npos);
  TrainRequest r = request("solver");
  r.solver = "gradient-descent";
  s = core.submit(r, demos());
  EXPECT_FALSE(s.accepted);
  EXPECT_NE(s.message.find("train request field solver = 'gradient-descent'"), std::string::npos) << s.message;
  core.wait_idle();
  EXPECT_TRUE(sink.results.empty());
  TrainerConfig c = small_config();
  c.progress_period_s = 2;
  try {
    TrainerCore bad(c, {}, {});
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "trainer parameter progress_period_s = 2: must be in (0, 1]");
  }
}
