// itest_plugin_source — an out-of-tree replacement for example_source, loaded by name from a plugin file
// (a composition's `plugins:`). It is written against the public component API only
// (<pbd/component.hpp>, the generated IDL types) and reproduces the example samples' documented
// deterministic content (components/examples/include/pbd/examples/example_data.hpp): every value and
// payload byte is a splitmix64-style mix of (seed, seq, index).
#include <pbd/component.hpp>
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

constexpr size_t kValues = 4;

uint64_t mix(uint64_t seed, uint64_t seq, uint64_t index) {
  uint64_t z = seed * 0x9E3779B97F4A7C15ull + seq * 0xD1B54A32D192ED03ull + index * 0x8CB92BA72F3D8DD7ull + 1;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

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
        .write("out", &PluginSource::out_, "example/samples", pbd::QosSpec::event(), "the samples");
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
    const auto seed = static_cast<uint64_t>(params().seed);
    sample_.schema_version(pbd::msg::ExampleSample_SCHEMA_VERSION);
    sample_.source(key_);
    sample_.seq(seq_);
    sample_.stamp_ns(clock().now_ns());
    sample_.values().resize(kValues);
    for (size_t k = 0; k < kValues; ++k) sample_.values()[k] = static_cast<double>(mix(seed, seq_, k) >> 11) * 0x1.0p-53;
    const auto n = static_cast<size_t>(params().payload_bytes);
    sample_.payload().resize(n);
    for (size_t j = 0; j < n; ++j) sample_.payload()[j] = static_cast<uint8_t>(mix(seed, seq_, 1000 + j / 8) >> (8 * (j % 8)));
    if (out_.write(sample_) == pbd::WriteResult::Ok) ++seq_;
    if (params().count > 0 && seq_ >= static_cast<uint64_t>(params().count)) {
      done_ = true;
      ctx().cancel(timer_);
      log().info("plugin source sent all " + std::to_string(seq_) + " samples");
    }
  }

  pbd::Output<pbd::msg::ExampleSample> out_;
  pbd::msg::ExampleSample sample_;
  std::string key_;
  uint64_t seq_ = 0;
  pbd::TimerId timer_ = 0;
  bool done_ = false;
};

}  // namespace itest

PBD_REGISTER_COMPONENT(itest::PluginSource)
