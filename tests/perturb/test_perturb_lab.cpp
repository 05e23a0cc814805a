// The simulated lab with a perturbation schedule of every kind, in lockstep on the simulator's clock:
// config/compositions/sim_lab_perturb.yaml itself (only the DDS domain, the controller's ports and the output folder
// changed) with the shipped scenario set config/perturbations/recovery.yaml: a baseline, a push at mid-path, a target
// jump, 30 / 80 ms state delays (below the executor's 0.12 s staleness limit: ridden through), 20 % state drops, a
// 150 ms state delay and a 300 ms stall (above it: the arm stops and stays stopped until the injector, as the
// operator, starts it again), a force push and a jittered state stream. Each entry fires in its execution and is
// published on perturbation/events (a probe reads them); the injector's table says every execution did what its entry
// expects (the jittered stream too: the relay's notes on perturbation/holds keep the simulator in lockstep through its
// holes), and the perturbations changed the path where they should. DDS domain 35, ursim ports + 1800.
#include "../common/host_test_util.hpp"
#include "../lab/sim_lab_util.hpp"

#include <pbd/component.hpp>
#include <pbd/composition_loader.hpp>
#include <pbd/msg/Execution.h>
#include <pbd/runtime.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <mutex>
#include <unistd.h>

namespace fs = std::filesystem;

namespace pbd::test {

/// Collects perturbation/events (the test reads them after the run).
struct EventProbeParams {};
class PerturbationEventProbe : public pbd::ComponentWith<EventProbeParams> {
public:
  static void declare(pbd::Declare<PerturbationEventProbe>& d) {
    d.type("test_perturbation_event_probe", "test: collects perturbation/events")
        .read("events", &PerturbationEventProbe::in_, "perturbation/events", pbd::QosSpec::event(), "what was injected");
  }
  void on_configure() override {
    in_.on_sample([](const pbd::msg::Perturbation& e, const pbd::SampleInfo&) {
      std::lock_guard<std::mutex> l(mu());
      events().push_back(e);
    });
  }
  static std::mutex& mu() {
    static std::mutex m;
    return m;
  }
  static std::vector<pbd::msg::Perturbation>& events() {
    static std::vector<pbd::msg::Perturbation> e;
    return e;
  }

private:
  pbd::Input<pbd::msg::Perturbation> in_;
};

}  // namespace pbd::test

PBD_REGISTER_COMPONENT(pbd::test::PerturbationEventProbe)

TEST(PerturbLab, EveryPerturbationKindChangesTheRunAsScheduledAndTheExecutorRecoversAsExpected) {
  const fs::path out = fs::temp_directory_path() / ("pbd_perturb_lab_" + std::to_string(::getpid()));
  fs::remove_all(out);
  pbd::Composition c = pbd::load_composition(std::string(PBD_SOURCE_DIR) + "/config/compositions/sim_lab_perturb.yaml");
  c.dds.domain = 35;
  using pbd::test::find_component;
  find_component(c, "ursim")->params["port_base"] = int64_t{1800};
  find_component(c, "bridge")->params["port_base"] = int64_t{1800};
  find_component(c, "recorder")->params["dataset_dir"] = (out / "datasets").string();
  find_component(c, "trainer")->params["model_dir"] = (out / "models").string();
  find_component(c, "runner")->params["report_dir"] = out.string();
  find_component(c, "runner")->params["exit_when_done"] = false;
  find_component(c, "injector")->params["schedule"] = std::string(PBD_SOURCE_DIR) + "/config/perturbations/recovery.yaml";
  find_component(c, "injector")->params["report_dir"] = out.string();
  pbd::ProcessSpec probe = c.processes.back();
  probe.name = "probe";
  probe.ends_launch = false;
  probe.components = {pbd::test::component("test_perturbation_event_probe", "event_probe")};
  c.processes.push_back(probe);
  ASSERT_TRUE(pbd::test::run_lab_until_report(c, out / "report.csv", std::chrono::seconds(240))) << "no report";
  ASSERT_TRUE(fs::exists(out / "recovery.csv")) << "the injector wrote no table";
  std::ifstream md(out / "recovery.md");
  std::printf("%s\n", std::string((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>()).c_str());

  // execution,scenario,converged,stable,as_expected,time_to_converge_s,time_to_reconverge_s,max_deviation_m,
  // max_deviation_baseline_m,final_error_m,stopped_motion_m,stops,restarts,min_separation_m,speed_at_closest_mps,verdict
  const auto rows = pbd::test::read_csv(out / "recovery.csv");
  std::map<std::string, std::vector<std::string>> by;
  for (const auto& r : rows) {
    ASSERT_EQ(r.size(), 16u);
    by[r[1]] = r;
  }
  const std::vector<std::string> scenarios = {"baseline", "push_mid_path", "target_jump", "state_delay_30ms",
                                              "state_delay_80ms", "state_drop_20pct", "state_delay_150ms",
                                              "state_stall_300ms", "force_push", "state_jitter_10_50ms"};
  ASSERT_EQ(rows.size(), scenarios.size());
  for (size_t i = 0; i < scenarios.size(); ++i) {
    ASSERT_TRUE(by.count(scenarios[i])) << scenarios[i] << " has no row of its own (fired in another execution?)";
    const auto& r = by[scenarios[i]];
    EXPECT_EQ(r[0], std::to_string(i)) << scenarios[i];
    EXPECT_EQ(r[15].find("not fired"), std::string::npos) << scenarios[i] << ": " << r[15];
    EXPECT_EQ(r[4], "1") << scenarios[i] << ": " << r[15];   // what the schedule expects
    EXPECT_EQ(r[2], "1") << scenarios[i];                    // converged in the end (after the restart if stopped)
    // final error: reported, bounded loosely: the executor stops steering once within its 0.5 mm tolerance, and a model
    // taught at real time may approach fast and overshoot while the zero command decelerates it (1.8 mm unperturbed,
    // 10.8 mm under the 30 ms delay seen once: it converged on a state 30 ms old at speed)
    EXPECT_LE(std::stod(r[9]), i == 0 ? 0.002 : 0.015) << scenarios[i];
  }
  auto col = [&](const std::string& s, int k) { return std::stod(by[s][static_cast<size_t>(k)]); };
  // ridden through: no stop; above the staleness limit: one stop, one restart, still while stopped
  for (const char* s : {"push_mid_path", "target_jump", "state_delay_30ms", "state_delay_80ms", "state_drop_20pct",
                        "force_push"}) {
    EXPECT_EQ(by[s][11], "0") << s;
    EXPECT_EQ(by[s][12], "0") << s;
  }
  for (const char* s : {"state_delay_150ms", "state_stall_300ms"}) {
    EXPECT_EQ(by[s][11], "1") << s;
    EXPECT_EQ(by[s][12], "1") << s;
    EXPECT_LE(col(s, 10), 0.001) << s;
    EXPECT_GT(col(s, 5), col("baseline", 5) + 0.5) << s;   // the wait for the operator costs time
  }
  // the spatial perturbations moved the path away from the baseline's (the temporal ones need not)
  EXPECT_GT(col("push_mid_path", 8), 0.005);
  EXPECT_GT(col("force_push", 8), 0.001);   // the simulated controller's reference tracking resists a force (~3 mm)
  EXPECT_GT(col("target_jump", 8), 0.02);   // it ends at the jumped target, 4.2 cm from the baseline's

  // every entry was published once on perturbation/events, in its execution, with its kind
  std::lock_guard<std::mutex> l(pbd::test::PerturbationEventProbe::mu());
  const auto& ev = pbd::test::PerturbationEventProbe::events();
  ASSERT_EQ(ev.size(), scenarios.size() - 1);
  const std::map<std::string, pbd::msg::PerturbationKind> kinds = {
      {"push_mid_path", pbd::msg::PERTURB_PUSH},        {"target_jump", pbd::msg::PERTURB_TARGET_JUMP},
      {"state_delay_30ms", pbd::msg::PERTURB_DELAY},    {"state_delay_80ms", pbd::msg::PERTURB_DELAY},
      {"state_drop_20pct", pbd::msg::PERTURB_DROP},     {"state_delay_150ms", pbd::msg::PERTURB_DELAY},
      {"state_stall_300ms", pbd::msg::PERTURB_STALL},   {"force_push", pbd::msg::PERTURB_PUSH},
      {"state_jitter_10_50ms", pbd::msg::PERTURB_JITTER}};
  for (const auto& e : ev) {
    ASSERT_TRUE(kinds.count(e.name())) << e.name();
    EXPECT_EQ(e.kind(), kinds.at(e.name())) << e.name();
    EXPECT_EQ(e.schema_version(), pbd::msg::Perturbation_SCHEMA_VERSION);
    EXPECT_EQ(scenarios[e.execution()], e.name());
  }
  fs::remove_all(out);
}
