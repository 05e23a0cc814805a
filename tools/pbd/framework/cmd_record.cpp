// pbd record -o FILE [TOPIC...] — records topics of a DDS domain into MCAP (pbd::bag::Recorder): every topic
// when none is named, raw CDR with the IDL text of contract types as omgidl schemas. Ctrl-C (SIGINT/SIGTERM)
// closes the file and prints the summary; SIGUSR1 takes a snapshot in --snapshot mode.
#include "common.hpp"

#include <pbd/bag/recorder.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <thread>

#include <sys/statvfs.h>

namespace {

std::atomic<bool> g_stop{false};
std::atomic<int> g_snapshots{0};
void on_stop(int) { g_stop = true; }
void on_snapshot(int) { ++g_snapshots; }

int run(const pbd::cli::Args& args);
const pbd::cli::Command cmd{
    "record", "record topics of a DDS domain to an MCAP file (all topics when none is named)",
    "  pbd record -o FILE [TOPIC...] [options] [--domain N | --composition FILE [--machine M] [--identity ID]]\n"
    "    -o FILE                 output file (.mcap); with splits/snapshots FILE_000.mcap, FILE_001.mcap, ...\n"
    "    TOPIC...                record these topics (default: every topic discovered)\n"
    "    --regex RE              also record topics whose whole name matches RE (repeatable)\n"
    "    --exclude RE            never record topics matching RE (repeatable); --exclude-topic NAME likewise\n"
    "    --compression C         zstd (default), lz4 or none\n"
    "    --chunk-size BYTES      uncompressed bytes per chunk (default 1048576)\n"
    "    --chunk-seconds S       close a chunk after S s of log time or idle time (default 1): what a kill can lose\n"
    "    --sync                  fdatasync after every chunk (survives a power cut; default: write(2) per chunk)\n"
    "    --split-size MB         next file after MB megabytes (10^6 bytes)\n"
    "    --split-duration S      next file after S seconds of log time\n"
    "    --snapshot S            ring-buffer mode: keep the last S seconds, write them on SIGUSR1 or a\n"
    "                            RECORDING_SNAPSHOT command (--snapshot-size MB caps the ring, default 256)\n"
    "    --paused                start stopped: a RECORDING_START on recording/control opens the file\n"
    "    --name NAME             recorder name on recording/control and recording/status (default pbd-record)\n"
    "    --queue N               writer-thread queue capacity in samples (default 20000); --queue-mb MB (default 256)\n"
    "    --depth N               reader history depth per topic (default 100)\n"
    "    --duration S            stop after S seconds (default: until Ctrl-C)\n"
    "    --overwrite             replace existing files\n"
    "    --quiet                 no summary at the end",
    &run};

bool number(const std::string& v, double& out, double min) { return pbd::cli::fw::to_double(v, out) && out >= min; }

int run(const pbd::cli::Args& all) {
  pbd::inspect::Target target;
  pbd::cli::Args args;
  int rc = 0;
  if (!pbd::cli::fw::target_options(cmd, all, target, args, rc)) return rc;
  pbd::bag::DdsRecorderOptions o;
  double duration = 0;
  bool quiet = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto val = [&]() -> std::optional<std::string> { return pbd::cli::fw::value(cmd, args, i, rc); };
    double d = 0;
    if (a == "-o" || a == "--output") {
      auto v = val();
      if (!v) return rc;
      o.core.output = *v;
    } else if (a == "--regex" || a == "--exclude" || a == "--exclude-topic") {
      auto v = val();
      if (!v) return rc;
      (a == "--regex" ? o.selection.include : a == "--exclude" ? o.selection.exclude : o.selection.exclude_topics).push_back(*v);
    } else if (a == "--compression") {
      auto v = val();
      if (!v) return rc;
      if (*v == "zstd") o.core.compression = pbd::mcap::Compression::Zstd;
      else if (*v == "lz4") o.core.compression = pbd::mcap::Compression::Lz4;
      else if (*v == "none") o.core.compression = pbd::mcap::Compression::None;
      else return pbd::cli::usage_error(cmd, "--compression needs zstd, lz4 or none, got " + *v);
    } else if (a == "--chunk-size" || a == "--split-size" || a == "--snapshot-size" || a == "--queue" || a == "--queue-mb" ||
               a == "--depth") {
      auto v = val();
      if (!v) return rc;
      if (!number(*v, d, 1)) return pbd::cli::usage_error(cmd, a + " needs a number >= 1, got " + *v);
      if (a == "--chunk-size") o.core.chunk_size = static_cast<uint64_t>(d);
      if (a == "--split-size") o.core.split_bytes = static_cast<uint64_t>(d * 1e6);
      if (a == "--snapshot-size") o.core.snapshot_bytes = static_cast<uint64_t>(d * 1e6);
      if (a == "--queue") o.core.queue_messages = static_cast<size_t>(d);
      if (a == "--queue-mb") o.core.queue_bytes = static_cast<uint64_t>(d * 1e6);
      if (a == "--depth") o.reader_depth = static_cast<int>(std::min(d, 100000.0));
    } else if (a == "--chunk-seconds" || a == "--split-duration" || a == "--snapshot" || a == "--duration") {
      auto v = val();
      if (!v || !pbd::cli::fw::seconds(cmd, a, *v, d, rc)) return rc;
      const auto ns = static_cast<int64_t>(d * 1e9);
      if (a == "--chunk-seconds") o.core.chunk_duration_ns = ns;
      if (a == "--split-duration") o.core.split_duration_ns = ns;
      if (a == "--snapshot") {
        o.core.snapshot = true;
        o.core.snapshot_duration_ns = ns;
      }
      if (a == "--duration") duration = d;
    } else if (a == "--name") {
      auto v = val();
      if (!v) return rc;
      o.core.recorder_name = *v;
    } else if (a == "--sync") {
      o.core.durability = pbd::mcap::Durability::FlushAndSync;
    } else if (a == "--paused") {
      o.core.start_stopped = true;
    } else if (a == "--overwrite") {
      o.core.overwrite = true;
    } else if (a == "--quiet") {
      quiet = true;
    } else if (!a.empty() && a[0] == '-') {
      return pbd::cli::usage_error(cmd, "unknown option " + a);
    } else {
      o.selection.topics.push_back(a);
    }
  }
  bool have_output = false;
  for (size_t i = 0; i < args.size(); ++i) have_output = have_output || args[i] == "-o" || args[i] == "--output";
  if (!have_output) return pbd::cli::usage_error(cmd, "-o FILE is required");

  std::signal(SIGINT, on_stop);
  std::signal(SIGTERM, on_stop);
  std::signal(SIGUSR1, on_snapshot);
  std::unique_ptr<pbd::bag::Recorder> rec;
  try {
    auto domain = std::make_shared<pbd::raw::Domain>(target.composition, target.machine, "pbd-record/" + o.core.recorder_name);
    rec = std::make_unique<pbd::bag::Recorder>(domain, o);
    std::cerr << "pbd record: recording " << (o.selection.topics.empty() && o.selection.include.empty() ? "every topic" : "the selected topics")
              << " of " << target.describe() << " to " << pbd::bag::file_name(o.core, 0) << (o.core.start_stopped ? " (stopped until RECORDING_START)" : "")
              << "; Ctrl-C stops\n";
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(duration);
    int snapshots = 0;
    while (!g_stop && (duration <= 0 || std::chrono::steady_clock::now() < end)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      for (; snapshots < g_snapshots; ++snapshots) rec->command(pbd::bag::Command::Snapshot, "SIGUSR1");
    }
    rec->close();
    const auto st = rec->status();
    if (!quiet) std::cout << pbd::bag::summary_text(st);
    rec.reset();
    return st.error.empty() ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "pbd record: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace
