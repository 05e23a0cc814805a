// pbd::bag — the MCAP recorder on DDS: discovers topics and types at run time (pbd::raw), takes every
// selected topic as raw CDR with one reader thread per topic, and hands the samples to RecorderCore
// (recorder_core.hpp), whose writer thread writes the files. Used by `pbd record` and the `mcap_recorder`
// component. Remote control: pbd::msg::RecordingControl on recording/control, status
// pbd::msg::RecordingStatus on recording/status (idl/Recording.idl).
//
//   auto domain = std::make_shared<pbd::raw::Domain>(composition, machine, "pbd-record");
//   pbd::bag::Recorder rec(domain, options);      // records from now on (or waits for START)
//   ...  rec.status();  rec.close();  std::cout << summary_text(rec.status());
//
// Dropped samples, per topic: reader side = gaps in each writer's RTPS sequence numbers (network loss,
// reader history overflow; at least SAMPLE_LOST + SAMPLE_REJECTED), writer-thread side = pushes refused by
// the full queue. Gaps among the historical samples a transient-local writer sends a late-joining recorder
// (source time before the reader existed) are not counted: the writer kept only its history.
#pragma once

#include <pbd/bag/recorder_core.hpp>
#include <pbd/raw.hpp>

#include <memory>
#include <string>

namespace pbd::msg {
class RecordingStatus;
class RecordingControl;
}  // namespace pbd::msg

namespace pbd::bag {

struct DdsRecorderOptions {
  RecorderOptions core;
  TopicSelection selection;
  int reader_depth = 100;                        ///< KEEP_LAST depth of each raw reader [samples]
  bool control = true;                           ///< read recording/control and write recording/status
                                                 ///< through raw endpoints (the component uses its ports)
  std::string control_topic = "recording/control";
  std::string status_topic = "recording/status";
  double status_period_s = 1.0;                  ///< status at least this often [s] (and on every change)
  /// Tests: called by each topic's reader thread (with the topic) before it takes from its reader, e.g. to
  /// hold it so that the reader's history overflows deterministically. Empty in production.
  std::function<void(const std::string& topic)> reader_hook;
};

class Recorder {
public:
  /// Starts discovery; throws Error (bad regex, existing file) or ConfigError (DDS).
  Recorder(std::shared_ptr<raw::Domain> domain, DdsRecorderOptions options);
  ~Recorder();   ///< close()
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  void command(Command c, const std::string& request_id = "") { core_->command(c, request_id); }
  /// Obeys a control message when it addresses this recorder (empty or equal `recorder` name).
  void control(const pbd::msg::RecordingControl& m);
  RecorderStatus status() const { return core_->status(); }
  /// Topics recorded so far (readers created).
  size_t topics() const;
  /// Stops the readers, drains the queue, closes the file. Idempotent.
  void close();
  RecorderCore& core() { return *core_; }
  /// Called after every state or file change (from the writer thread) — the component publishes then.
  void on_change(std::function<void()> fn);

private:
  struct Impl;
  std::unique_ptr<RecorderCore> core_;
  std::unique_ptr<Impl> impl_;
};

/// The status message of `s` (recorder name and host from the options).
void to_msg(const RecorderStatus& s, const std::string& recorder, const std::string& host, int64_t stamp_ns,
            pbd::msg::RecordingStatus& out);
/// Command of a control message; false for an enumerator this build does not know.
bool command_of(const pbd::msg::RecordingControl& m, Command& out);

}  // namespace pbd::bag
