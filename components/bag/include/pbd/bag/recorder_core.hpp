// pbd::bag — the recorder's core, free of DDS entities: topic selection, a bounded hand-off queue to one
// writer thread, MCAP files laid out per conventions.hpp (split by size or duration, snapshot ring buffer
// written on a trigger), start / pause / stop, and the count of every sample not written. The DDS side
// (recorder.hpp: discovery, raw readers, the control topic) feeds it raw::Sample values; tests feed it
// directly.
//
//   pbd::bag::RecorderCore core(options);           // starts the writer thread
//   int t = core.add_topic({"robot/state", "pbd::msg::RobotState", true, qos});
//   core.push(t, std::move(sample));                // any thread; never blocks on disk (false: queue full, counted)
//   core.command(Command::Split);                   // ordered with the samples pushed before it
//   core.close();                                   // drains the queue, closes the file; status() / summary_text()
#pragma once

#include <pbd/bag/conventions.hpp>
#include <pbd/mcap/mcap.hpp>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <regex>
#include <string>
#include <thread>
#include <vector>

namespace pbd::bag {

/// Which topics are recorded. Empty `topics` and `include`: every topic. A topic is taken when it is one
/// of `topics` or matches one of `include` (ECMAScript regex, the whole name), and then dropped when it is
/// one of `exclude_topics` or matches one of `exclude`.
struct TopicSelection {
  std::vector<std::string> topics;          ///< exact names
  std::vector<std::string> include;         ///< regexes
  std::vector<std::string> exclude_topics;  ///< exact names
  std::vector<std::string> exclude;         ///< regexes
};

class TopicFilter {
public:
  /// Throws Error naming a pattern that is not a valid regex.
  explicit TopicFilter(const TopicSelection& s = {});
  bool matches(const std::string& topic) const;

private:
  TopicSelection s_;
  std::vector<std::regex> include_, exclude_;
};

enum class RecorderState { Recording, Paused, Stopped, Snapshot };
const char* to_string(RecorderState s);   ///< "recording", "paused", "stopped", "snapshot"

enum class Command { Start, Pause, Stop, Snapshot, Split };
const char* to_string(Command c);         ///< "start", ...

struct RecorderOptions {
  std::string output = "recording.mcap";  ///< file (or, with split / snapshot, the name files are derived from)
  bool overwrite = false;                 ///< replace existing files (else opening one is an error)
  mcap::Compression compression = mcap::Compression::Zstd;
  int compression_level = 0;              ///< 0: the library's default
  uint64_t chunk_size = 1 << 20;          ///< uncompressed bytes per chunk [bytes]
  int64_t chunk_duration_ns = 1'000'000'000;   ///< a chunk is closed once it spans this much log time, and
                                               ///< an open chunk after this much idle time [ns] (bounds a kill's loss)
  mcap::Durability durability = mcap::Durability::Flush;
  uint64_t split_bytes = 0;               ///< next file once a file has this many bytes (0: no split)
  int64_t split_duration_ns = 0;          ///< next file once a file spans this much log time (0: no split)
  bool snapshot = false;                  ///< ring-buffer mode: nothing is written until Command::Snapshot
  int64_t snapshot_duration_ns = 30'000'000'000;   ///< the ring keeps this much log time [ns]
  uint64_t snapshot_bytes = 256ull << 20; ///< ... and at most this many payload bytes
  size_t queue_messages = 20000;          ///< hand-off queue capacity [samples]
  uint64_t queue_bytes = 256ull << 20;    ///< hand-off queue capacity [payload bytes]
  bool start_stopped = false;             ///< begin Stopped (a Start command opens the first file)
  std::string recorder_name = "pbd-record";   ///< in the files' kMetaRecording and the status
  std::string host;                       ///< empty: gethostname()
  /// The omgidl schema text of a type, nullptr for a type this build does not know (recorded with
  /// schema id 0). Empty: pbd::idl::idl_text (this build's IDL contract).
  std::function<const char*(const std::string& type)> schema_text;
  /// Log time of a sample without a reception time, and of commands [ns since the Unix epoch]. Empty:
  /// the system clock.
  std::function<int64_t()> clock;
  /// Tests: called by the writer thread before it takes each batch from the queue (e.g. to hold it, so
  /// that a full queue is provoked deterministically). Empty in production.
  std::function<void()> writer_hook;
};

/// The file names a recording uses: without split and snapshot the first file is `output` itself and
/// later ones (after Stop/Start, Split) `<stem>_NNN<ext>` with NNN = 001, 002, ...; with split or snapshot
/// every file is `<stem>_NNN<ext>` from 000 (`run.mcap` → `run_000.mcap`, `run_001.mcap`, ...).
std::string file_name(const RecorderOptions& o, uint32_t index);

/// What was seen of one writer (metadata record kMetaWriter).
struct WriterInfo {
  std::string topic, type, guid, participant, participant_name, host, pid, machine;
  raw::Qos qos;
};

struct TopicStats {
  std::string topic, type;
  bool keyed = false;
  bool has_schema = false;         ///< the type's IDL text was known (else schema id 0)
  uint64_t received = 0;           ///< samples handed to the core (push)
  uint64_t written = 0;            ///< samples written to files (data, dispose, unregister)
  uint64_t bytes = 0;              ///< payload bytes written
  uint64_t dropped_reader = 0;     ///< lost before push (set by the DDS side)
  uint64_t dropped_queue = 0;      ///< refused by push: queue full
  uint64_t paused = 0;             ///< taken while paused / stopped / evicted from the snapshot ring (not drops)
};

struct RecorderStatus {
  RecorderState state = RecorderState::Stopped;
  std::string file;                ///< open file ("" when none)
  std::vector<std::string> files;  ///< files closed so far, in order
  uint64_t messages = 0, bytes = 0, dropped = 0;   ///< totals (bytes: file bytes of every file)
  size_t queue_peak = 0;           ///< most samples ever waiting in the queue
  std::string error;               ///< last error ("" when none)
  std::string last_request_id;
  std::vector<TopicStats> topics;  ///< sorted by topic name
};

/// The summary printed at the end of `pbd record`: files, per-topic counts and drops.
std::string summary_text(const RecorderStatus& s);

class RecorderCore {
public:
  explicit RecorderCore(RecorderOptions o);
  ~RecorderCore();   ///< close()
  RecorderCore(const RecorderCore&) = delete;
  RecorderCore& operator=(const RecorderCore&) = delete;

  /// Registers a topic (any thread); returns its index for push(). The same topic again returns the same
  /// index (the first type wins: another type name throws Error naming both).
  int add_topic(const TopicInfo& t);
  /// A writer of a recorded topic (kMetaWriter record in the open file and in every later file).
  void add_writer(const WriterInfo& w);
  /// Hands a sample to the writer thread. Never blocks on disk, never throws: false when the queue is full
  /// (the sample is dropped and counted as dropped_queue). log_time = s.reception_time_ns (or the clock).
  bool push(int topic, raw::Sample&& s);
  /// Sets the count of samples of `topic` lost before push (absolute, monotonic).
  void set_dropped_reader(int topic, uint64_t total);
  /// Queues a command behind the samples pushed so far (the writer thread obeys it in order).
  void command(Command c, const std::string& request_id = "");
  /// Waits until everything pushed and commanded so far has been handled.
  void drain();
  /// Drains, closes the open file (summary written), stops the writer thread. Idempotent.
  void close();

  RecorderStatus status() const;
  /// Called by the writer thread after every state change, file change and error (not on a DDS thread).
  void on_change(std::function<void()> fn);

private:
  struct Item;
  struct File;
  struct Topic;
  void run();
  void handle(Item& it);
  void write_sample(int topic, raw::Sample& s, int64_t log_time);
  void open_file();
  void close_file();
  void fail(const std::string& what);
  void do_snapshot();
  void changed();
  int64_t now() const;
  Topic& topic_at(int i);

  RecorderOptions o_;
  mutable std::mutex mu_;                  // topics_, writers_, queue_, status fields
  std::condition_variable cv_, drained_cv_;
  std::deque<Item> queue_;
  uint64_t queued_bytes_ = 0;
  size_t queue_peak_ = 0;
  uint64_t pushed_ = 0, handled_ = 0;      // items, for drain()
  bool closing_ = false, closed_ = false;
  std::vector<std::unique_ptr<Topic>> topics_;
  std::vector<WriterInfo> writers_;
  std::vector<WriterInfo> new_writers_;    // not yet in the open file
  // Writer-thread state (status copies under mu_).
  std::atomic<RecorderState> state_{RecorderState::Stopped};
  std::unique_ptr<File> file_;
  uint32_t next_index_ = 0;
  std::deque<Item> ring_;
  uint64_t ring_bytes_ = 0;
  std::string file_name_, error_, last_request_;
  std::vector<std::string> files_;
  uint64_t closed_bytes_ = 0;
  std::function<void()> on_change_;
  std::thread thread_;
};

}  // namespace pbd::bag
