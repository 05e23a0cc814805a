// pbd examples — example_source: publishes pbd::msg::ExampleSample on `example/samples` at a fixed rate.
#pragma once

#include <pbd/component.hpp>
#include <pbd/examples/example_data.hpp>
#include <pbd/msg/Example.h>

#include <atomic>

namespace pbd::examples {

struct ExampleSourceParams {
  double rate_hz = 10.0;          // samples per second [Hz], 0.001..100000
  int64_t count = 0;              // samples to send, then stop (0: no limit)
  int64_t payload_bytes = 16;     // payload length of every sample [bytes], 0..16 MiB
  int64_t seed = 1;               // seed of the deterministic content
  std::string source;             // value of the `source` key (empty: the component name)
  int64_t wait_for_readers = 0;   // send only once this many readers are matched
};

class ExampleSource : public pbd::ComponentWith<ExampleSourceParams> {
public:
  static void declare(pbd::Declare<ExampleSource>& d);
  void on_configure() override;
  void on_activate() override;
  void on_deactivate() override;
  void on_shutdown() override;

  uint64_t sent() const { return sent_.load(); }   ///< samples written so far
  uint64_t digest() const { return digest_.value(); }   ///< ExampleDigest of the samples written (executor thread)
  int matched() const { return out_.matched(); }    ///< readers matched by the output

private:
  void tick();
  pbd::Output<pbd::msg::ExampleSample> out_;
  pbd::msg::ExampleSample sample_;
  std::string source_;
  uint64_t seq_ = 0;
  std::atomic<uint64_t> sent_{0};
  pbd::TimerId timer_ = 0;
  bool done_ = false;
  ExampleDigest digest_;          // of every sample written (Ok)
  uint64_t write_errors_ = 0;
};

}  // namespace pbd::examples
