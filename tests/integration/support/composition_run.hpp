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
  std::string digest;        ///< order-independent digest of every sample received ("0x…", 16 hex digits)
  /// The received data in a form that must be identical between deployments of the same composition:
  /// "expected_count=… seed=… ok=… bad=… missing=… duplicates=… extra=… complete=… digest=0x…".
  std::string data_signature() const;
};

SinkReport load_report(const std::string& path);

/// The fixed content every same-data test sends: seed, count, rate, payload. The stream is reliable
/// keep-all (pbd::examples::example_stream_qos()): a sample lost on the wire, or written before the reader
/// side has matched the writer, is repaired at any rate; 200 Hz is a realistic robot-state rate.
struct SameDataParams {
  int64_t seed = 4242;
  int64_t count = 400;
  double rate_hz = 200;
  int64_t payload_bytes = 256;
};

/// Template variables for the source/sink templates: DOMAIN, SEED, COUNT, RATE, PAYLOAD, REPORT, and TOPIC
/// (the stream's topic, unique to this run: "itest/<pid>_<n>/samples").
std::map<std::string, std::string> same_data_vars(int domain, const SameDataParams& p, const std::string& report);

/// Renders tests/integration/templates/NAME into DIR/OUT and returns the path.
std::string make_composition(const TempDir& dir, const std::string& template_name, const std::string& out_name,
                             const std::map<std::string, std::string>& vars);

/// `pbd launch FILE [--machine M]`, optionally inside network namespace NS; output to LOG.
Child launch(const std::string& file, const std::string& machine, const std::string& log, const std::string& netns = "");

/// Polls the report until it says complete (bounded). Returns the last report read.
SinkReport wait_complete(const std::string& report, std::chrono::milliseconds timeout);

/// The expected signature of a complete, clean run of SameDataParams p (its digest from the deterministic
/// formula of pbd::examples_data: seq 0..count-1 exactly once each).
std::string expected_signature(const SameDataParams& p);
/// The digest the source side logged ("sent all N samples, digest 0x…"), "" if the log has none.
std::string logged_source_digest(const std::string& log);

/// Last lines of a file, for failure messages.
std::string tail(const std::string& text, size_t lines = 40);

}  // namespace pbd::itest
