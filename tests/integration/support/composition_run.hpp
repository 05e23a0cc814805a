// pbd integration tests — compositions from templates, `pbd launch` children, example_sink reports.
#pragma once

#include "harness.hpp"

#include <cstdint>
#include <map>
#include <string>

namespace pbd::itest {

/// What example_sink wrote into its `report:` YAML file (see components/examples/src/example_sink.cpp).
struct SinkReport {
  bool loaded = false;       ///< the file exists and parses
  std::string error;         ///< why not loaded
  std::string text;          ///< the file as written
  int64_t expected_count = -1, seed = -1;
  int64_t received = -1, ok = -1, bad = -1, missing = -1, duplicates = -1, extra = -1;
  bool complete = false;
  std::string first_bad;
  /// The received data in a form that must be identical between deployments of the same composition:
  /// "expected_count=… seed=… ok=… bad=… missing=… duplicates=… extra=… complete=…".
  std::string data_signature() const;
};

SinkReport load_report(const std::string& path);

/// The fixed content every same-data test sends: seed, count, rate, payload. The topic is reliable
/// keep-last 10 (QosSpec::event()): the rate keeps 10 samples (200 ms) above the writer's 100 ms heartbeat
/// period, so a sample lost on the wire (or sent before the reader side has matched) is repaired, not dropped.
struct SameDataParams {
  int64_t seed = 4242;
  int64_t count = 150;
  double rate_hz = 50;
  int64_t payload_bytes = 256;
};

/// Template variables for the source/sink templates: DOMAIN, SEED, COUNT, RATE, PAYLOAD, REPORT.
std::map<std::string, std::string> same_data_vars(int domain, const SameDataParams& p, const std::string& report);

/// Renders tests/integration/templates/NAME into DIR/OUT and returns the path.
std::string make_composition(const TempDir& dir, const std::string& template_name, const std::string& out_name,
                             const std::map<std::string, std::string>& vars);

/// `pbd launch FILE [--machine M]`, optionally inside network namespace NS; output to LOG.
Child launch(const std::string& file, const std::string& machine, const std::string& log, const std::string& netns = "");

/// Polls the report until it says complete (bounded). Returns the last report read.
SinkReport wait_complete(const std::string& report, std::chrono::milliseconds timeout);

/// The expected signature of a complete, clean run of SameDataParams p.
std::string expected_signature(const SameDataParams& p);

/// Last lines of a file, for failure messages.
std::string tail(const std::string& text, size_t lines = 40);

}  // namespace pbd::itest
