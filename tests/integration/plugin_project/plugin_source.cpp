// itest_plugin_source — an out-of-tree replacement for example_source, loaded by name from a plugin file
// (a composition's `plugins:`). It is written against the exported package only: the component API
// (<pbd/component.hpp>, pbd::runtime) and the example data helpers (<pbd/examples/example_data.hpp>,
// pbd::examples_data), so its samples are made by the same fill_example_sample as example_source's.
#include <pbd/component.hpp>
#include <pbd/examples/example_data.hpp>
#include <pbd/examples/example_qos.hpp>
#include <pbd/msg/Example.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>

namespace itest {

struct Params {
  double rate_hz = 10.0;          // samples per second [Hz]
  int64_t count = 0;              // samples to send, then stop (0: no limit)
  int64_t payload_bytes = 16;     // payload length [bytes]
  int64_t seed = 1;               // seed of the deterministic content
  std::string source;             // value of the `source` key (empty: the component name)
  int64_t wait_for_readers = 0;   // send only once this many readers are matched
};

class PluginSource : public pbd::ComponentWith<Params> {
public:
  static void declare(pbd::Declare<PluginSource>& d) {
    d.type("itest_plugin_source", "Out-of-tree plugin: the example samples, built outside the pbdds tree")
        .param("rate_hz", &Params::rate_hz, "Hz", 0.001, 100000.0, "samples per second")
        .param("count", &Params::count, "1", 0.0, std::nullopt, "samples to send, then stop (0: no limit)")
        .param("payload_bytes", &Params::payload_bytes, "bytes", 0.0, 16.0 * 1024 * 1024, "payload length")
        .param("seed", &Params::seed, "1", 0.0, std::nullopt, "seed of the deterministic content")
        .param("source", &Params::source, "value of the `source` key (empty: the component name)")
        .param("wait_for_readers", &Params::wait_for_readers, "1", 0.0, 1000.0, "send once this many readers match")
        .write("out", &PluginSource::out_, "example/samples", pbd::examples::example_stream_qos(), "the samples");
  }

  void on_configure() override { key_ = params().source.empty() ? ctx().name() : params().source; }

  void on_activate() override {
    const auto period = std::chrono::nanoseconds(static_cast<int64_t>(std::llround(1e9 / params().rate_hz)));
    timer_ = ctx().every(period, [this] { tick(); });
  }

  void on_deactivate() override { ctx().cancel(timer_); }

  void on_shutdown() override { log().info("plugin source sent " + std::to_string(seq_) + " samples"); }

private:
  void tick() {
    if (done_ || (params().wait_for_readers > 0 && out_.matched() < params().wait_for_readers)) return;
    pbd::examples::fill_example_sample(sample_, key_, static_cast<uint64_t>(params().seed), seq_,
                                       static_cast<size_t>(params().payload_bytes), clock().now_ns());
    sample_.schema_version(0);   // left to the runtime, which stamps TopicTraits<T>::schema_version
    if (out_.write(sample_) == pbd::WriteResult::Ok) {
      digest_.add(sample_);
      ++seq_;
    }
    if (params().count > 0 && seq_ >= static_cast<uint64_t>(params().count)) {
      done_ = true;
      ctx().cancel(timer_);
      log().info("plugin source sent all " + std::to_string(seq_) + " samples, digest " +
                 pbd::examples::digest_hex(digest_.value()));
    }
  }

  pbd::Output<pbd::msg::ExampleSample> out_;
  pbd::msg::ExampleSample sample_;
  pbd::examples::ExampleDigest digest_;
  std::string key_;
  uint64_t seq_ = 0;
  pbd::TimerId timer_ = 0;
  bool done_ = false;
};

}  // namespace itest

PBD_REGISTER_COMPONENT(itest::PluginSource)
