// The `mcap_recorder` component: a thin adapter over pbd::bag::Recorder for compositions. Records the topics of
// the other processes of the domain (discovered at run time, raw CDR) to MCAP while it is active: activation
// opens a file (the first is `output`, later activations the next numbered file), deactivation closes it.
// recording/control (RecordingControl) starts / pauses / stops / snapshots / splits; recording/status
// (RecordingStatus) on every change and every status_period_s. It records on a DDS participant of its own
// (pbd::raw::own_domain, the process's domain and discovery settings), so it can share a process with other
// components and records its own process's topics too, system/heartbeat included.
#include <pbd/bag/recorder.hpp>
#include <pbd/component.hpp>
#include <pbd/msg/Recording.h>
#include <pbd/raw.hpp>
#include <pbd/topic_traits.hpp>

#include <chrono>
#include <memory>
#include <mutex>

namespace pbd::bag {

struct McapRecorderParams {
  std::string output = "recording.mcap";
  std::vector<std::string> topics;          // empty (and no include): every topic
  std::vector<std::string> include;
  std::vector<std::string> exclude;
  std::string compression = "zstd";
  int64_t chunk_size = 1 << 20;
  double chunk_s = 1.0;
  bool sync = false;
  double split_mb = 0;
  double split_s = 0;
  double snapshot_s = 0;
  double snapshot_mb = 256;
  int64_t queue = 20000;
  double queue_mb = 256;
  int64_t depth = 100;
  bool overwrite = false;
  double status_period_s = 1.0;
};

class McapRecorder : public pbd::ComponentWith<McapRecorderParams> {
public:
  static void declare(pbd::Declare<McapRecorder>& d) {
    d.type("mcap_recorder", "Records every topic of the domain (or a selection) to MCAP as raw CDR with omgidl schemas "
                            "while active; remote start/pause/stop/snapshot; dropped samples counted")
        .param("output", &Params::output, "file to write (with split/snapshot: OUTPUT_000.mcap, ...)")
        .param("topics", &Params::topics, "topics to record (empty and no include: every topic)")
        .param("include", &Params::include, "regexes: also record topics whose whole name matches")
        .param("exclude", &Params::exclude, "regexes: never record topics whose whole name matches")
        .choice("compression", &Params::compression, {"zstd", "lz4", "none"}, "chunk compression")
        .param("chunk_size", &Params::chunk_size, "bytes", 4096.0, 1073741824.0, "uncompressed bytes per chunk")
        .param("chunk_s", &Params::chunk_s, "s", 0.01, 3600.0, "a chunk spans at most this long (what a kill can lose)")
        .param("sync", &Params::sync, "fdatasync after every chunk (survives a power cut)")
        .param("split_mb", &Params::split_mb, "MB", 0.0, 1e7, "next file after this many 10^6 bytes (0: no split)")
        .param("split_s", &Params::split_s, "s", 0.0, 1e7, "next file after this much log time (0: no split)")
        .param("snapshot_s", &Params::snapshot_s, "s", 0.0, 3600.0,
               "ring-buffer mode keeping this long, written on RECORDING_SNAPSHOT (0: continuous)")
        .param("snapshot_mb", &Params::snapshot_mb, "MB", 1.0, 1e6, "ring-buffer size cap")
        .param("queue", &Params::queue, "1", 1.0, 1e7, "writer-thread queue capacity [samples]")
        .param("queue_mb", &Params::queue_mb, "MB", 1.0, 1e5, "writer-thread queue capacity [10^6 bytes]")
        .param("depth", &Params::depth, "1", 1.0, 100000.0, "reader history depth per topic [samples]")
        .param("overwrite", &Params::overwrite, "replace existing files")
        .param("status_period_s", &Params::status_period_s, "s", 0.05, 60.0, "recording/status at least this often")
        .read("control", &McapRecorder::control_in_, "recording/control", pbd::QosSpec::event(),
              "start / pause / stop / snapshot / split")
        .when_inactive()
        .write("status", &McapRecorder::status_out_, "recording/status", pbd::QosSpec::latched(),
               "state, file, counts and drops per topic")
        .when_inactive();
  }

  void on_configure() override {
    const Params& p = params();
    DdsRecorderOptions o;
    o.core.output = p.output;
    o.core.overwrite = p.overwrite;
    o.core.compression = p.compression == "lz4"    ? pbd::mcap::Compression::Lz4
                         : p.compression == "none" ? pbd::mcap::Compression::None
                                                   : pbd::mcap::Compression::Zstd;
    o.core.chunk_size = static_cast<uint64_t>(p.chunk_size);
    o.core.chunk_duration_ns = static_cast<int64_t>(p.chunk_s * 1e9);
    o.core.durability = p.sync ? pbd::mcap::Durability::FlushAndSync : pbd::mcap::Durability::Flush;
    o.core.split_bytes = static_cast<uint64_t>(p.split_mb * 1e6);
    o.core.split_duration_ns = static_cast<int64_t>(p.split_s * 1e9);
    o.core.snapshot = p.snapshot_s > 0;
    if (o.core.snapshot) o.core.snapshot_duration_ns = static_cast<int64_t>(p.snapshot_s * 1e9);
    o.core.snapshot_bytes = static_cast<uint64_t>(p.snapshot_mb * 1e6);
    o.core.queue_messages = static_cast<size_t>(p.queue);
    o.core.queue_bytes = static_cast<uint64_t>(p.queue_mb * 1e6);
    o.core.start_stopped = true;   // activation starts it
    o.core.recorder_name = ctx().name();
    o.reader_depth = static_cast<int>(p.depth);
    o.selection.topics = p.topics;
    o.selection.include = p.include;
    o.selection.exclude = p.exclude;
    // The control and status topics are this component's ports: not recorded.
    o.selection.exclude_topics = {control_in_.topic(), status_out_.topic()};
    o.control = false;
    name_ = ctx().name();
    // A participant of its own (not the process's): it sees the topics of its own process too and can register
    // raw the type names its process registered compiled (system/heartbeat, ...).
    recorder_ = std::make_unique<Recorder>(pbd::raw::own_domain(ctx(), "mcap_recorder/" + ctx().process() + "/" + ctx().name()),
                                           o);   // throws naming a bad regex / existing file
    host_ = o.core.host;
    recorder_->on_change([this] { ctx().post([this] { publish(); }); });
    control_in_.on_sample([this](const pbd::msg::RecordingControl& m, const pbd::SampleInfo&) {
      if (recorder_) recorder_->control(m);
    });
    timer_ = ctx().every(std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(p.status_period_s)),
                         [this] { publish(); });
  }

  void on_activate() override {
    if (recorder_) recorder_->command(Command::Start, "activate");
  }
  void on_deactivate() override {
    if (recorder_) recorder_->command(Command::Stop, "deactivate");
  }
  void on_cleanup() override { release(); }
  void on_shutdown() override { release(); }

private:
  void publish() {
    if (!recorder_) return;
    to_msg(recorder_->status(), name_, host_, clock().now_ns(), status_);
    status_out_.write(status_);
  }
  void release() {
    if (timer_) ctx().cancel(timer_);
    timer_ = 0;
    if (!recorder_) return;
    recorder_->close();
    const RecorderStatus s = recorder_->status();
    log().info(summary_text(s));
    to_msg(s, name_, host_, clock().now_ns(), status_);
    status_out_.write(status_);
    recorder_.reset();   // releases this process's raw::Domain before the participant goes
  }

  pbd::Input<pbd::msg::RecordingControl> control_in_;
  pbd::Output<pbd::msg::RecordingStatus> status_out_;
  std::unique_ptr<Recorder> recorder_;
  pbd::msg::RecordingStatus status_;
  std::string name_, host_;
  pbd::TimerId timer_ = 0;
};

}  // namespace pbd::bag

PBD_REGISTER_COMPONENT(pbd::bag::McapRecorder)
