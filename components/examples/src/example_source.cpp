// pbd examples — example_source.
#include <pbd/examples/example_data.hpp>
#include <pbd/examples/example_qos.hpp>
#include <pbd/examples/example_source.hpp>

#include <cmath>

namespace pbd::examples {

void ExampleSource::declare(pbd::Declare<ExampleSource>& d) {
  d.type("example_source", "Publishes deterministic ExampleSample messages (framework tests, demos, benchmarks)")
      .param("rate_hz", &Params::rate_hz, "Hz", 0.001, 100000.0, "samples per second")
      .param("count", &Params::count, "1", 0.0, std::nullopt, "samples to send, then stop (0: no limit)")
      .param("payload_bytes", &Params::payload_bytes, "bytes", 0.0, 16.0 * 1024 * 1024, "payload length of every sample")
      .param("seed", &Params::seed, "1", 0.0, std::nullopt, "seed of the deterministic content")
      .param("source", &Params::source, "value of the `source` key (empty: the component name)")
      .param("wait_for_readers", &Params::wait_for_readers, "1", 0.0, 1000.0,
             "send only once this many readers are matched (the stream is reliable keep-all: a matched "
             "reader gets every sample from the first on)")
      .write("out", &ExampleSource::out_, "example/samples", example_stream_qos(), "the samples");
}

void ExampleSource::on_configure() {
  source_ = params().source.empty() ? ctx().name() : params().source;
  sample_.payload().reserve(static_cast<size_t>(params().payload_bytes));
  sample_.values().reserve(kExampleValues);
}

void ExampleSource::on_activate() {
  const auto period = std::chrono::nanoseconds(static_cast<int64_t>(std::llround(1e9 / params().rate_hz)));
  timer_ = ctx().every(std::max(period, std::chrono::nanoseconds(1)), [this] { tick(); });
}

void ExampleSource::on_deactivate() {
  ctx().cancel(timer_);
  timer_ = 0;
}

void ExampleSource::on_shutdown() {
  log().info("sent " + std::to_string(seq_) + " samples, digest " + digest_hex(digest_.value()) +
             (write_errors_ ? ", " + std::to_string(write_errors_) + " writes failed (retried)" : std::string()));
}

void ExampleSource::tick() {
  if (done_) {
    return;
  }
  if (params().wait_for_readers > 0 && out_.matched() < params().wait_for_readers) {
    return;
  }
  fill_example_sample(sample_, source_, static_cast<uint64_t>(params().seed), seq_,
                      static_cast<size_t>(params().payload_bytes), clock().now_ns());
  // Start condition: the writer has matched the reader(s). The reader side may match the writer a little
  // later (discovery is not symmetric); the keep-all reliable stream keeps every sample until each
  // matched reader has acknowledged it, so those first samples are repaired, not lost.
  const pbd::WriteResult r = out_.write(sample_);
  if (r == pbd::WriteResult::Ok) {
    digest_.add(sample_);
    ++seq_;
    sent_.store(seq_);
  } else if (r == pbd::WriteResult::Error) {
    ++write_errors_;   // not sent (history full for 100 ms): the same seq is written again next tick
  }
  if (params().count > 0 && seq_ >= static_cast<uint64_t>(params().count)) {
    done_ = true;
    ctx().cancel(timer_);
    log().info("sent all " + std::to_string(seq_) + " samples, digest " + digest_hex(digest_.value()));
  }
}

}  // namespace pbd::examples

PBD_REGISTER_COMPONENT(pbd::examples::ExampleSource)
