// The preprocessor and trainer components over DDS (the learning process of the lab, a host of its own): bad
// demonstrations (a NaN, one ending far from the others) are refused by index while the rest train; the trainer is
// stopped mid-solve (its process shut down at the first progress report) and, restarted on the same journal, serves
// the request; only a verified model is published (latched: a reader that joins later gets it). DDS domain 232.
#include "../common/host_test_util.hpp"
#include <pbd/component.hpp>
#include <pbd/lab/conversions.hpp>
#include <pbd/runtime.hpp>
#include <pbd/topic_traits.hpp>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <limits>
#include <mutex>
#include <random>
#include <thread>
#include <unistd.h>

using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

/// Publishes synthetic demonstrations and a train request; records training sets, progress and models.
class LearnProbe : public pbd::Component {
public:
  static void declare(pbd::Declare<LearnProbe>& d) {
    d.type("test_learn_probe", "Demonstration source and result sink of the learning tests")
        .write("demos", &LearnProbe::demos_out_, "demos/raw", pbd::QosSpec::latched(), "demonstrations")
        .write("request", &LearnProbe::request_out_, "trainer/request", pbd::QosSpec::latched(), "request")
        .read("processed", &LearnProbe::set_in_, "demos/processed", pbd::QosSpec::latched(), "training sets")
        .read("progress", &LearnProbe::progress_in_, "trainer/progress", pbd::QosSpec::event(), "progress")
        .read("model", &LearnProbe::model_in_, "models/ds", pbd::QosSpec::latched(), "models");
  }
  void on_configure() override {
    set_in_.on_sample([this](const pbd::msg::TrainingSet& s, const pbd::SampleInfo&) {
      std::lock_guard<std::mutex> l(mu_);
      set_ = s;
      ++sets_;
    });
    progress_in_.on_sample([this](const pbd::msg::TrainProgress& p, const pbd::SampleInfo&) {
      std::lock_guard<std::mutex> l(mu_);
      ++progress_;
      last_progress_ = p;
    });
    model_in_.on_sample([this](const pbd::msg::DsModel& m, const pbd::SampleInfo&) {
      std::lock_guard<std::mutex> l(mu_);
      model_ = m;
      ++models_;
    });
  }
  void publish_demos() {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-0.02, 0.02);
    for (int n = 0; n < 6; ++n) {
      pbd::recorder::Demonstration d;
      d.dataset = "curve";
      d.index = n;
      d.robot_id = "ur10";
      const double s0[3] = {0.15 + u(rng), 0.10 + u(rng), 0.05 + u(rng)};
      const double end_shift = n == 4 ? 0.2 : 0.0;   // demo 4 ends far from the others
      const int N = 150 + 10 * n;                     // unequal lengths
      for (int i = 0; i < N; ++i) {
        const double tau = static_cast<double>(i) / (N - 1), s = tau * tau * tau * (10 - 15 * tau + 6 * tau * tau);
        d.time_s.push_back(0.01 * i);
        for (int c = 0; c < 3; ++c) {
          const double via = 0.5 * s0[c] + (c == 2 ? 0.06 : 0.0);
          d.positions.push_back((1 - s) * (1 - s) * s0[c] + 2 * s * (1 - s) * via + s * s * (c == 0 ? end_shift : 0.0));
        }
        for (int c = 0; c < 3; ++c) d.orientations.push_back(0.0);
        for (int j = 0; j < 6; ++j) d.joints.push_back(0.0);
      }
      if (n == 2) d.positions[3 * 50 + 1] = std::numeric_limits<double>::quiet_NaN();   // demo 2: a NaN
      demos_out_.write(pbd::lab::to_msg(d));
    }
  }
  void request() {
    pbd::msg::TrainRequest r;
    r.schema_version(pbd::TopicTraits<pbd::msg::TrainRequest>::schema_version);
    r.request_id("curve-1");
    r.dataset("curve");
    r.model_name("curve");
    request_out_.write(r);
  }
  struct Snapshot {
    int sets = 0, progress = 0, models = 0;
    pbd::msg::TrainingSet set;
    pbd::msg::DsModel model;
  };
  Snapshot snap() {
    std::lock_guard<std::mutex> l(mu_);
    return {sets_, progress_, models_, set_, model_};
  }

private:
  pbd::Output<pbd::msg::Demonstration> demos_out_;
  pbd::Output<pbd::msg::TrainRequest> request_out_;
  pbd::Input<pbd::msg::TrainingSet> set_in_;
  pbd::Input<pbd::msg::TrainProgress> progress_in_;
  pbd::Input<pbd::msg::DsModel> model_in_;
  std::mutex mu_;
  int sets_ = 0, progress_ = 0, models_ = 0;
  pbd::msg::TrainingSet set_;
  pbd::msg::TrainProgress last_progress_;
  pbd::msg::DsModel model_;
};
PBD_REGISTER_COMPONENT(LearnProbe)

using pbd::test::eventually;

pbd::HostOptions options() { return pbd::test::quiet_host_options(); }

}  // namespace

TEST(LearnComponents, BadDemosRefusedByIndexTheRestTrainAndARestartedTrainerServesTheRequest) {
  const fs::path dir = fs::temp_directory_path() / ("pbd_lab_learn_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  pbd::Composition c;
  c.name = "learn-test";
  c.dds.domain = 232;
  pbd::MachineSpec m;
  m.name = "local";
  m.address = "127.0.0.1";
  c.machines.push_back(m);
  pbd::ProcessSpec src, learn;
  src.name = "source";
  src.machine = learn.machine = "local";
  pbd::ComponentInstance probe, pre, tr;
  probe.type = "test_learn_probe";
  probe.name = "probe";
  src.components = {probe};
  pre.type = "preprocessor";
  pre.name = "preprocessor";
  pre.params = {{"min_demos", int64_t{3}}, {"max_end_distance", 0.05}, {"debounce_s", 0.2}};
  tr.type = "trainer";
  tr.name = "trainer";
  tr.params = {{"k", int64_t{2}}, {"threads", int64_t{1}}, {"model_dir", (dir / "models").string()},
               {"journal_dir", (dir / "journal").string()}, {"progress_period_s", 0.05}};
  learn.name = "learn";
  learn.components = {pre, tr};
  c.processes = {src, learn};

  pbd::ProcessHost source(c, "source", options());
  ASSERT_TRUE(source.start().ok);
  auto* p = dynamic_cast<LearnProbe*>(source.component("probe"));
  ASSERT_NE(p, nullptr);
  p->publish_demos();   // latched: the learning process gets them when it joins
  {
    pbd::ProcessHost learner(c, "learn", options());
    ASSERT_TRUE(learner.start().ok);
    ASSERT_TRUE(eventually([&] { return p->snap().sets >= 1; }));
    const auto set = p->snap().set;
    EXPECT_EQ(set.schema_version(), 2);
    EXPECT_EQ(set.demo_indices(), (std::vector<int32_t>{0, 1, 3, 5}));   // 2 (NaN) and 4 (ends far) refused
    EXPECT_GT(set.scale(), 0.0);
    p->request();
    ASSERT_TRUE(eventually([&] { return p->snap().progress >= 1 || p->snap().models >= 1; }));
    learner.shutdown();   // mid-solve (or, on a fast machine, just after): the request stays journaled until done
  }
  pbd::ProcessHost again(c, "learn", options());   // restarted on the same journal
  ASSERT_TRUE(again.start().ok);
  ASSERT_TRUE(eventually([&] { return p->snap().models >= 1; }, 120s));
  const auto model = p->snap().model;
  EXPECT_EQ(model.name(), "curve");
  EXPECT_EQ(model.schema_version(), 2);
  EXPECT_GT(model.stability_margin(), 0.0);   // IDL convention: > 0 is stable
  EXPECT_FALSE(model.model_file().empty());
  EXPECT_TRUE(fs::exists(dir / "models" / "curve.yaml"));
  const pbd::seds::ModelFile f = pbd::lab::from_msg(model);   // the model file round trip verifies stability
  EXPECT_EQ(f.model.d, 3);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(f.model.target(i), 0.0, 0.01);
  again.shutdown();
  source.shutdown();
  fs::remove_all(dir);
}
