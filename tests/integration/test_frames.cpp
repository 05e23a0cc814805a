// Large frames (issue 7 item 4): a pbd::msg::DepthFrame stream (640x480 uint16, 614 KB) at 30 Hz from
// depth_frame_source to depth_frame_sink through the real `pbd launch`:
//  - with the reliable profile (pbd.large_frame_reliable, config/qos/pbdds.xml) every frame arrives with
//    its content, and the sink's order-independent digest equals the deterministic formula's and the one
//    the source reports: (a) both components in one process, (b) two processes, (c) two network
//    namespaces (root; the transport settings the measurements call for, composition/README.md);
//  - with the declared best-effort keep-last 1 default, frames lost on the wire (UDP between two
//    processes with small socket buffers: one lost 64 KB fragment loses the frame) are counted and
//    reported: the sink's `missing` = frames sent − frames received, and the runtime's own count of the
//    input (`lost`, Fast DDS SampleLost: writer sequence gaps) is in the report, in the launcher log and
//    in `pbd status`.
// Each run leases its DDS domain (DomainLease) and a topic unique to the run.
#include "composition_run.hpp"

#include <pbd/examples/depth_frame_data.hpp>
#include <pbd/examples/example_data.hpp>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <memory>
#include <optional>
#include <sstream>
#include <thread>

using namespace pbd::itest;

namespace {

constexpr int64_t kSeed = 777;
constexpr auto kStopGrace = 10000ms;

/// `key: value` pairs of a report (depth_frame_sink / depth_frame_source), as text.
struct Report {
  bool loaded = false;
  std::string text, error;
  std::map<std::string, std::string> v;
  int64_t num(const std::string& k) const {
    auto it = v.find(k);
    return it == v.end() ? -1 : std::stoll(it->second);
  }
  std::string str(const std::string& k) const {
    auto it = v.find(k);
    return it == v.end() ? "" : it->second;
  }
};

Report load(const std::string& path) {
  Report r;
  r.text = read_file(path);
  if (r.text.empty()) {
    r.error = "no report at " + path;
    return r;
  }
  try {
    const YAML::Node n = YAML::Load(r.text);
    for (const auto& kv : n) r.v[kv.first.as<std::string>()] = kv.second.as<std::string>();
    r.loaded = true;
  } catch (const std::exception& e) {
    r.error = "report " + path + " does not parse: " + e.what();
  }
  return r;
}

enum class Placement { OneProcess, TwoProcesses, TwoMachines };

struct FrameRun {
  Placement placement = Placement::OneProcess;
  int64_t count = 60;                  // 2 s at 30 Hz
  double rate_hz = 30;
  bool reliable = true;                // pbd.large_frame_reliable profiles; false: declared best-effort keep-last 1
  std::string transport;               // dds.transport map ("" = Fast DDS defaults)
};

class Frames : public ::testing::Test {
protected:
  void SetUp() override {
    shm_clean();
    dir_ = std::make_unique<TempDir>("pbd-itest-frames");
  }
  void TearDown() override { dir_.reset(); }

  std::string composition(const FrameRun& run, const std::string& addr_a = "127.0.0.1",
                          const std::string& addr_b = "127.0.0.1") {
    std::ostringstream rate;
    rate << run.rate_hz;
    std::string consumer;
    if (run.placement != Placement::OneProcess) {
      consumer = std::string("  - name: consumer\n    machine: ") +
                 (run.placement == Placement::TwoMachines ? "beta" : "alpha") +
                 "\n    restart: never\n    components:";
    }
    std::map<std::string, std::string> vars = {
        {"DOMAIN", std::to_string(domain_.id())},
        {"QOS_FILE", source_dir() + "/../../config/qos/pbdds.xml"},
        {"TRANSPORT", run.transport.empty() ? "" : ", transport: " + run.transport},
        {"ADDR_A", addr_a},
        {"ADDR_B", addr_b},
        {"TOPIC", "itest/" + unique_tag() + "/depth"},
        {"SOURCE_QOS", run.reliable ? "qos: { out: pbd.large_frame_reliable.writer }, " : ""},
        {"SINK_QOS", run.reliable ? "qos: { in: pbd.large_frame_reliable.reader }, " : ""},
        {"COUNT", std::to_string(run.count)},
        {"SEED", std::to_string(kSeed)},
        {"RATE", rate.str()},
        {"WIDTH", "640"},
        {"HEIGHT", "480"},
        {"SOURCE_REPORT", source_report()},
        {"REPORT", sink_report()},
        {"CONSUMER", consumer}};
    return make_composition(*dir_, "frames.yaml.in", "frames.yaml", vars);
  }
  std::string sink_report() const { return *dir_ / "sink.yaml"; }
  std::string source_report() const { return *dir_ / "source.yaml"; }

  /// Waits until the source has sent every frame (and, reliable, the sink is complete), lets the last
  /// frames arrive, stops the launchers (SIGINT: the sink writes its final report) and returns it.
  Report run_to_end(const FrameRun& run, std::vector<Child*> launchers, std::string* logs) {
    bool exited = false;
    const bool sent = poll_until(60000ms, [&] {
      for (Child* c : launchers) exited = exited || !c->running();
      const Report s = load(source_report());
      return exited || (s.loaded && s.str("done") == "true");
    }, 100ms) && !exited;
    for (Child* c : launchers) *logs += "---- " + c->log_file() + "\n" + tail(c->log(), 60);
    EXPECT_TRUE(sent) << "the source did not send its " << run.count << " frames in time\n" << *logs;
    if (run.reliable) {
      EXPECT_TRUE(poll_until(20000ms, [&] {
        const Report r = load(sink_report());
        return r.loaded && r.str("complete") == "true";
      }, 100ms)) << "sink not complete: " << read_file(sink_report()) << "\n" << *logs;
    } else {
      std::this_thread::sleep_for(1000ms);   // best-effort: whatever is still on its way (no way to wait for it)
    }
    return load(sink_report());
  }

  void stop_all(std::vector<Child*> launchers) {
    for (Child* c : launchers) {
      EXPECT_EQ(c->stop(kStopGrace), std::optional<int>(0)) << "pbd launch did not exit cleanly\n" << tail(c->log(), 60);
    }
  }

  /// A reliable run: every frame, every pixel (the sink checks each against the formula), equal digests.
  void expect_every_frame(const FrameRun& run, std::vector<Child*> launchers) {
    std::string logs;
    run_to_end(run, launchers, &logs);
    stop_all(launchers);
    const Report r = load(sink_report());
    const Report s = load(source_report());
    ASSERT_TRUE(r.loaded && s.loaded) << r.error << " " << s.error << "\n" << logs;
    EXPECT_EQ(s.num("sent"), run.count) << s.text;
    EXPECT_EQ(r.num("ok"), run.count) << r.text << logs;
    EXPECT_EQ(r.num("received"), run.count) << r.text;
    EXPECT_EQ(r.num("corrupt"), 0) << r.str("first_corrupt");
    EXPECT_EQ(r.num("missing"), 0) << r.text;
    EXPECT_EQ(r.num("duplicates"), 0) << r.text;
    EXPECT_EQ(r.num("lost"), 0) << r.text;
    EXPECT_EQ(r.str("complete"), "true") << r.text;
    const std::string formula = pbd::examples::digest_hex(
        pbd::examples::expected_depth_stream_digest(kSeed, static_cast<uint64_t>(run.count), 640, 480));
    EXPECT_EQ(r.str("digest"), formula) << r.text;
    EXPECT_EQ(s.str("digest"), formula) << s.text;
  }

  DomainLease domain_;
  std::unique_ptr<TempDir> dir_;
};

// (a) Both components in one process (intra-process delivery), Fast DDS default transports.
TEST_F(Frames, ReliableOneProcessEveryFrameArrivesWithEqualDigest) {
  FrameRun run;
  run.placement = Placement::OneProcess;
  Child launcher = launch(composition(run), "", *dir_ / "launch.log");
  expect_every_frame(run, {&launcher});
}

// (b) Two container processes on one host (shared memory), with the segment sized for the frames.
TEST_F(Frames, ReliableTwoProcessesEveryFrameArrivesWithEqualDigest) {
  FrameRun run;
  run.placement = Placement::TwoProcesses;
  run.transport = "{ shm_segment_bytes: 8388608 }";
  Child launcher = launch(composition(run), "", *dir_ / "launch.log");
  ASSERT_TRUE(poll_until(10000ms, [&] {
    return !find_descendants(launcher.pid(), {"container", "producer"}).empty() &&
           !find_descendants(launcher.pid(), {"container", "consumer"}).empty();
  })) << tail(launcher.log());
  expect_every_frame(run, {&launcher});
}

// Best-effort keep-last 1 (the declared default) over UDP between two processes whose receive buffers
// (64 KiB requested) hold about one of a frame's ten 64 KB fragments: frames are lost, and every loss is
// accounted for: missing = sent − received, in the sink's report, and the runtime counts the frames that
// never reached the input (`lost`) and says so in the log and in `pbd status`.
TEST_F(Frames, BestEffortLossesAreCountedAndReported) {
  FrameRun fr;
  fr.placement = Placement::TwoProcesses;
  fr.reliable = false;
  fr.count = 90;
  fr.transport = "{ shared_memory: false, socket_buffer_bytes: 65536 }";
  const std::string file = composition(fr);
  Child launcher = launch(file, "", *dir_ / "launch.log");
  std::string logs;
  run_to_end(fr, {&launcher}, &logs);
  // `pbd status` shows the runtime's count while the composition runs.
  const std::string status_log = *dir_ / "status.log";
  EXPECT_EQ(run({pbd_cli(), "status", "--composition", file, "--wait", "2"}, 20000ms, status_log), 0)
      << read_file(status_log);
  stop_all({&launcher});
  const Report r = load(sink_report());
  const Report s = load(source_report());
  ASSERT_TRUE(r.loaded && s.loaded) << r.error << " " << s.error << "\n" << logs;
  const int64_t sent = s.num("sent");
  EXPECT_EQ(sent, fr.count) << s.text;
  EXPECT_EQ(r.num("corrupt"), 0) << r.str("first_corrupt");   // a frame is whole or lost, never mixed
  EXPECT_EQ(r.num("duplicates"), 0) << r.text;
  EXPECT_EQ(r.num("received"), r.num("ok")) << r.text;
  EXPECT_GT(r.num("missing"), 0) << "no frame was lost: the test provoked nothing\n" << r.text;
  EXPECT_EQ(r.num("missing"), sent - r.num("received")) << r.text;
  // The runtime saw the losses itself (writer sequence gaps before the last frame received): every gap
  // the sink saw is one the runtime counted as lost or dropped (a full input queue).
  EXPECT_GT(r.num("lost"), 0) << r.text;
  EXPECT_EQ(r.num("lost") + r.num("dropped"), r.num("gaps")) << r.text;
  EXPECT_LE(r.num("gaps"), r.num("missing")) << r.text;
  const std::string log = launcher.log();
  EXPECT_NE(log.find("sample(s) lost before reaching the reader"), std::string::npos) << tail(log);
  EXPECT_NE(log.find("result: received " + std::to_string(r.num("received"))), std::string::npos) << tail(log);
  const std::string status = read_file(status_log);
  EXPECT_NE(status.find("sink"), std::string::npos) << status;
  EXPECT_NE(status.find("/" + r.str("lost") + " "), std::string::npos) << "the lost count is not in pbd status:\n" << status;
}

// (c) Two machines: network namespaces joined by a veth pair (UDP, like two hosts). Root only.
class NetnsFrames : public Frames {
protected:
  void SetUp() override {
    const std::string why = NetnsPair::unavailable_reason();
    if (!why.empty()) GTEST_SKIP() << why;
    Frames::SetUp();
  }
};

TEST_F(NetnsFrames, ReliableTwoMachinesEveryFrameArrivesWithEqualDigest) {
  NetnsPair net(domain_.id() - DomainLease::kFirst + 60);
  ASSERT_TRUE(net.ok()) << net.error();
  FrameRun run;
  run.placement = Placement::TwoMachines;
  // Measured (docs/benchmarks.md, pbd_bench_frames): with Fast DDS's default socket buffers (208 KiB here,
  // less than one frame) the reliable stream arrives only through repairs (p99 ~110 ms) and a best-effort
  // one loses ~20 % of the frames; 4 MiB buffers (net.core.rmem_max here) deliver every frame first time.
  run.transport = "{ socket_buffer_bytes: 4194304 }";
  const std::string file = composition(run, net.addr_a(), net.addr_b());
  Child alpha = launch(file, "alpha", *dir_ / "alpha.log", net.ns_a());
  Child beta = launch(file, "beta", *dir_ / "beta.log", net.ns_b());
  expect_every_frame(run, {&beta, &alpha});
}

// The setting the measurements call for between machines: with 4 MiB socket buffers the best-effort
// default loses nothing on the way (no gap between the first and the last frame received, nothing
// counted lost); with Fast DDS's default buffers (208 KiB, a third of a frame) 20-50 % of the frames
// were lost in the same setup (docs/benchmarks.md). Frames sent before the reader side had discovered
// the writer (startup) are not losses on the way: they show as a first seq above 0.
TEST_F(NetnsFrames, BestEffortTwoMachinesWithSocketBuffersLosesNothingOnTheWay) {
  NetnsPair net(domain_.id() - DomainLease::kFirst + 60);
  ASSERT_TRUE(net.ok()) << net.error();
  FrameRun fr;
  fr.placement = Placement::TwoMachines;
  fr.reliable = false;
  fr.count = 90;
  fr.transport = "{ socket_buffer_bytes: 4194304 }";
  const std::string file = composition(fr, net.addr_a(), net.addr_b());
  Child alpha = launch(file, "alpha", *dir_ / "alpha.log", net.ns_a());
  Child beta = launch(file, "beta", *dir_ / "beta.log", net.ns_b());
  std::string logs;
  run_to_end(fr, {&beta, &alpha}, &logs);
  stop_all({&beta, &alpha});
  const Report r = load(sink_report());
  ASSERT_TRUE(r.loaded) << r.error << "\n" << logs;
  EXPECT_EQ(r.num("corrupt"), 0) << r.str("first_corrupt");
  EXPECT_EQ(r.num("gaps"), 0) << r.text;
  EXPECT_EQ(r.num("lost"), 0) << r.text;
  EXPECT_EQ(r.num("dropped"), 0) << r.text;
  EXPECT_EQ(r.num("last_seq"), fr.count - 1) << r.text;
  EXPECT_EQ(r.num("missing"), r.num("first_seq")) << r.text;   // only frames before the first received
  EXPECT_LE(r.num("first_seq"), 15) << r.text;   // seen: 2-4 (within half a second of the start)
}

}  // namespace
