// The scripted teacher's training retries (components/simlab/src/scripted_teacher.cpp): a training run that
// trainer/progress reports FAILED is requested again with the next seed, up to `train_attempts` in all. The teacher
// has no DDS-free core, so it runs as a component against two fakes in the test process: an arm that reports
// freedrive on robot/state and a preprocessor's demos/processed (one demonstration), and a trainer that answers
// the first `fail` requests with TRAIN_FAILED and the next with TRAIN_DONE. The outcome is read from what the
// teacher writes (the requests: ids, seeds, count) and logs ("model published" / "no model"): no sleeps.
// DDS domains 28 and 29 (one per test).
#include "../common/host_test_util.hpp"

#include <pbd/component.hpp>
#include <pbd/msg/Demonstration.h>
#include <pbd/msg/Robot.h>
#include <pbd/msg/Training.h>
#include <pbd/runtime.hpp>
#include <pbd/topic_traits.hpp>

#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

using namespace std::chrono_literals;

namespace {

struct FakeTrainerParams {
  int64_t fail = 0;   // requests answered FAILED before one is DONE
};

struct SeenRequest {
  std::string id;
  uint64_t seed;
};

/// The arm (freedrive on, at rest), the preprocessor's one-demonstration training set and a trainer that fails.
class FakeTeachingCell : public pbd::ComponentWith<FakeTrainerParams> {
public:
  static void declare(pbd::Declare<FakeTeachingCell>& d) {
    d.type("test_fake_teaching_cell", "Test: arm in freedrive, a processed set and a trainer that fails on purpose")
        .param("fail", &Params::fail, "1", 0.0, 100.0, "requests answered TRAIN_FAILED before one is TRAIN_DONE")
        .read("request", &FakeTeachingCell::request_in_, "trainer/request", pbd::QosSpec::latched(), "the teacher's requests")
        .write("state", &FakeTeachingCell::state_out_, "robot/state", pbd::QosSpec::state_stream(), "the arm at rest")
        .write("processed", &FakeTeachingCell::processed_out_, "demos/processed", pbd::QosSpec::latched(), "one demo")
        .write("progress", &FakeTeachingCell::progress_out_, "trainer/progress", pbd::QosSpec::event(), "FAILED / DONE");
  }
  void on_configure() override {
    request_in_.on_sample([this](const pbd::msg::TrainRequest& r, const pbd::SampleInfo&) {
      int64_t n;
      {
        std::lock_guard<std::mutex> l(mu);
        requests.push_back({r.request_id(), r.seed()});
        n = static_cast<int64_t>(requests.size());
      }
      pbd::msg::TrainProgress p;
      p.schema_version(pbd::TopicTraits<pbd::msg::TrainProgress>::schema_version);
      p.request_id(r.request_id());
      p.model_name(r.model_name());
      p.phase(n <= params().fail ? pbd::msg::TRAIN_FAILED : pbd::msg::TRAIN_DONE);
      p.message(n <= params().fail ? "no stable model (the test's trainer fails on purpose)" : "");
      progress_out_.write(p);
    });
  }
  void on_activate() override {
    pbd::msg::TrainingSet t;
    t.schema_version(pbd::TopicTraits<pbd::msg::TrainingSet>::schema_version);
    t.dataset("arc");
    t.dim(3);
    t.lengths({10});
    t.demo_indices({0});
    processed_out_.write(t);
    loop_ = ctx().loop(10ms, [this] {
      pbd::msg::RobotState s;
      s.schema_version(pbd::TopicTraits<pbd::msg::RobotState>::schema_version);
      s.robot_id("ur10");
      s.stamp_ns(clock().now_ns());
      s.freedrive(true);
      s.tcp_pose().position().x(0.5);
      s.tcp_pose().position().z(0.4);
      state_out_.write(s);
    });
  }
  void on_deactivate() override { ctx().cancel(loop_); }

  std::mutex mu;
  std::vector<SeenRequest> requests;

private:
  pbd::Input<pbd::msg::TrainRequest> request_in_;
  pbd::Output<pbd::msg::RobotState> state_out_;
  pbd::Output<pbd::msg::TrainingSet> processed_out_;
  pbd::Output<pbd::msg::TrainProgress> progress_out_;
  pbd::TimerId loop_ = 0;
};

}  // namespace

PBD_REGISTER_COMPONENT(FakeTeachingCell)

namespace {

struct TeachRun {
  std::vector<SeenRequest> requests;
  std::vector<std::string> teacher_log;   // warnings and errors of the teacher, and its outcome line
  bool ended = false;                     // "model published" or "no model" logged
};

/// The teacher (one take, seed 7) against the fake cell until the teacher logs its outcome.
TeachRun teach(int domain, int64_t fail, int64_t train_attempts) {
  auto mu = std::make_shared<std::mutex>();
  auto log = std::make_shared<std::vector<std::string>>();
  pbd::HostOptions o = pbd::test::quiet_host_options();
  o.min_level = pbd::Logger::Level::Info;
  o.log_sink = [mu, log](pbd::Logger::Level, const std::string& prefix, const std::string& msg) {
    if (prefix.find("teacher") == std::string::npos) return;
    if (msg.find("request") == std::string::npos && msg.find("model") == std::string::npos) return;
    std::lock_guard<std::mutex> l(*mu);
    log->push_back(msg);
  };
  using pbd::test::component;
  pbd::Composition c = pbd::test::local_composition("teacher_retry", domain);
  pbd::test::add_process(c, "lab", {
      component("test_fake_teaching_cell", "cell", {{"fail", fail}}),
      component("scripted_teacher", "teacher",
                {{"demos", int64_t{1}}, {"duration_s", 0.2}, {"return_duration_s", 0.2}, {"settle_s", 0.0},
                 {"speed_variation", 0.0}, {"seed", int64_t{7}}, {"train_attempts", train_attempts}})});
  pbd::ProcessHost host(c, "lab", o);
  TeachRun run;
  const pbd::StartReport r = host.start();
  EXPECT_TRUE(r.ok) << r.str();
  if (!r.ok) return run;
  auto outcome = [&] {
    std::lock_guard<std::mutex> l(*mu);
    for (const auto& m : *log)
      if (m.find("model published") != std::string::npos || m.find("no model") != std::string::npos) return true;
    return false;
  };
  run.ended = pbd::test::eventually(outcome, 30s);
  auto* cell = dynamic_cast<FakeTeachingCell*>(host.component("cell"));
  EXPECT_NE(cell, nullptr);
  if (cell) {
    std::lock_guard<std::mutex> l(cell->mu);
    run.requests = cell->requests;
  }
  host.shutdown();
  std::lock_guard<std::mutex> l(*mu);
  run.teacher_log = *log;
  return run;
}

std::string dump(const TeachRun& r) {
  std::string s;
  for (const auto& q : r.requests) s += "request " + q.id + " seed " + std::to_string(q.seed) + "\n";
  for (const auto& m : r.teacher_log) s += "log: " + m + "\n";
  return s;
}

}  // namespace

// Two failed fits, then a good one: three requests, the first with the trainer's default seed (0), then 2 and 3,
// each with its own id; the teacher ends with the model after the third.
TEST(ScriptedTeacher, AFailedFitIsRequestedAgainWithTheNextSeedUntilAModelIsPublished) {
  const TeachRun r = teach(28, 2, 3);
  ASSERT_TRUE(r.ended) << "the teacher never logged its outcome\n" << dump(r);
  ASSERT_EQ(r.requests.size(), 3u) << dump(r);
  EXPECT_EQ(r.requests[0].id, "arc-7-1");
  EXPECT_EQ(r.requests[0].seed, 0u);
  EXPECT_EQ(r.requests[1].id, "arc-7-1-a2");
  EXPECT_EQ(r.requests[1].seed, 2u);
  EXPECT_EQ(r.requests[2].id, "arc-7-1-a3");
  EXPECT_EQ(r.requests[2].seed, 3u);
  int retries = 0;
  bool published = false, gave_up = false;
  for (const auto& m : r.teacher_log) {
    if (m.find("training again with the next seed") != std::string::npos) ++retries;
    if (m.find("request arc-7-1-a3: model published") != std::string::npos) published = true;
    if (m.find("no model") != std::string::npos) gave_up = true;
  }
  EXPECT_EQ(retries, 2) << dump(r);
  EXPECT_TRUE(published) << dump(r);
  EXPECT_FALSE(gave_up) << dump(r);
}

// Every fit fails: exactly train_attempts (2) requests, then the teacher gives up naming the parameter and sends
// nothing more (the fake cell would answer a third with DONE).
TEST(ScriptedTeacher, GivesUpAfterTrainAttemptsFailedFits) {
  const TeachRun r = teach(29, 2, 2);
  ASSERT_TRUE(r.ended) << "the teacher never logged its outcome\n" << dump(r);
  ASSERT_EQ(r.requests.size(), 2u) << dump(r);
  EXPECT_EQ(r.requests[0].seed, 0u);
  EXPECT_EQ(r.requests[1].id, "arc-7-1-a2");
  EXPECT_EQ(r.requests[1].seed, 2u);
  bool gave_up = false, published = false;
  for (const auto& m : r.teacher_log) {
    if (m.find("the last of 2 attempts (train_attempts): no model") != std::string::npos) gave_up = true;
    if (m.find("model published") != std::string::npos) published = true;
  }
  EXPECT_TRUE(gave_up) << dump(r);
  EXPECT_FALSE(published) << dump(r);
}
