// pbd_bench_record — the MCAP recorder under the lab's load: this program publishes 500 Hz robot/state, 30 Hz
// 614 KB kinect/depth DepthFrames and the simulated lab's other traffic at its rates (robot/cmd_twist 125 Hz,
// safety/status 30 Hz, executor/status 5 Hz, system/heartbeat 1 Hz × 12 components, system/clock 125 Hz), and a
// `pbd record` child process records every topic for --duration seconds per compression (none, lz4, zstd).
// Prints per run: file MB/s, the recorder's CPU (utime+stime / wall), dropped samples (published − recorded,
// and the recorder's own count), the time to open the file and to seek (first message of a 1 s window in
// the middle), median and worst of 20. Baseline in the same run: write(2) of the same byte rate into a file.
// Checks the free disk space first (and says how much it needs).
//   pbd_bench_record [--duration S] [--compressions none,lz4,zstd] [--dir DIR] [--domain N] [--pbd PATH] [--keep]
#include <pbd/bag/conventions.hpp>
#include <pbd/mcap/mcap.hpp>
#include <pbd/msg/Execution.h>
#include <pbd/msg/ExecutionPubSubTypes.h>
#include <pbd/msg/Robot.h>
#include <pbd/msg/RobotPubSubTypes.h>
#include <pbd/msg/Sensing.h>
#include <pbd/msg/SensingPubSubTypes.h>
#include <pbd/msg/System.h>
#include <pbd/msg/SystemPubSubTypes.h>
#include <pbd/raw.hpp>
#include <pbd/topic_traits.hpp>

#include <fastdds/rtps/common/SerializedPayload.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <sys/statvfs.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

namespace {

using Clock = std::chrono::steady_clock;

template <class T>
pbd::raw::Sample to_raw(const T& msg) {
  typename pbd::TopicTraits<T>::PubSubType ps;
  pbd::raw::Sample s;
  auto* m = const_cast<T*>(&msg);
  eprosima::fastrtps::rtps::SerializedPayload_t pl(ps.getSerializedSizeProvider(m)());
  ps.serialize(m, &pl);
  s.cdr.assign(pl.data, pl.data + pl.length);
  if (pbd::TopicTraits<T>::keyed) {
    eprosima::fastrtps::rtps::InstanceHandle_t h;
    ps.getKey(m, &h, false);
    s.has_key = true;
    std::memcpy(s.key.data(), h.value, 16);
  }
  return s;
}

int64_t wall_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

struct Stream {
  std::string topic, type;
  bool keyed = false;
  pbd::raw::Qos qos;
  double hz = 0;
  std::vector<pbd::raw::Sample> samples;   // rotated
  std::unique_ptr<pbd::raw::Writer> w;
  uint64_t written = 0;
  double next = 0;   // seconds from the start
};

/// CPU seconds (user + system) of a process from /proc/PID/stat.
double cpu_seconds(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const size_t close = s.rfind(')');
  if (close == std::string::npos) return 0;
  std::istringstream in(s.substr(close + 2));
  std::string field;
  unsigned long long ut = 0, st = 0;
  for (int i = 3; i <= 15 && in >> field; ++i) {
    if (i == 14) ut = std::stoull(field);
    if (i == 15) st = std::stoull(field);
  }
  return static_cast<double>(ut + st) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

bool g_no_depth = false;
bool g_default_transport = false;   // --default-transport: Fast DDS's built-in transports (no dds.transport)   // --no-depth: without the 614 KB frames (to tell their cost apart)

std::vector<Stream> make_streams() {
  std::vector<Stream> out;
  std::mt19937 rng(7);
  auto add = [&](std::string topic, std::string type, bool keyed, pbd::raw::Qos q, double hz) -> Stream& {
    Stream s;
    s.topic = std::move(topic);
    s.type = std::move(type);
    s.keyed = keyed;
    s.qos = q;
    s.hz = hz;
    out.push_back(std::move(s));
    return out.back();
  };
  pbd::raw::Qos best_effort, reliable;
  reliable.reliable = true;
  {
    auto& s = add("robot/state", "pbd::msg::RobotState", true, best_effort, 500);
    for (int i = 0; i < 64; ++i) {
      pbd::msg::RobotState m;
      m.schema_version(pbd::TopicTraits<pbd::msg::RobotState>::schema_version);
      m.robot_id("ur10");
      m.seq(static_cast<uint64_t>(i));
      m.tcp_pose().position().x(0.5 + 0.01 * std::sin(i * 0.1));
      m.tcp_pose().position().y(0.2 + 0.01 * std::cos(i * 0.1));
      for (int j = 0; j < 6; ++j) m.q()[j] = 0.1 * j + 0.001 * i;
      s.samples.push_back(to_raw(m));
    }
  }
  if (!g_no_depth) {
    auto& s = add("kinect/depth", "pbd::msg::DepthFrame", true, best_effort, 30);
    std::normal_distribution<double> noise(0, 2.0);
    for (int f = 0; f < 4; ++f) {   // a room-like depth image: a floor gradient, a box, sensor noise, holes
      pbd::msg::DepthFrame m;
      m.schema_version(pbd::TopicTraits<pbd::msg::DepthFrame>::schema_version);
      m.camera_id("kinect");
      m.seq(static_cast<uint64_t>(f));
      m.width(640);
      m.height(480);
      m.frame("kinect_depth");
      m.depth().resize(640 * 480);
      for (int y = 0; y < 480; ++y) {
        for (int x = 0; x < 640; ++x) {
          double d = 600 + 0.6 * y;
          if (x > 200 + 4 * f && x < 380 + 4 * f && y > 150 && y < 330) d = 520;
          d += noise(rng);
          if ((x * 7 + y * 13 + f) % 97 == 0) d = 2047;
          m.depth()[static_cast<size_t>(y * 640 + x)] = static_cast<uint16_t>(std::clamp(d, 0.0, 2047.0));
        }
      }
      s.samples.push_back(to_raw(m));
    }
  }
  {
    auto& s = add("robot/cmd_twist", "pbd::msg::TwistCommand", true, best_effort, 125);
    pbd::msg::TwistCommand m;
    m.schema_version(pbd::TopicTraits<pbd::msg::TwistCommand>::schema_version);
    m.robot_id("ur10");
    m.source("executor");
    for (int i = 0; i < 16; ++i) {
      m.twist().linear().x(0.01 * i);
      s.samples.push_back(to_raw(m));
    }
  }
  {
    auto& s = add("safety/status", "pbd::msg::SafetyStatus", true, best_effort, 30);
    pbd::msg::SafetyStatus m;
    m.schema_version(pbd::TopicTraits<pbd::msg::SafetyStatus>::schema_version);
    s.samples.push_back(to_raw(m));
  }
  {
    auto& s = add("executor/status", "pbd::msg::ExecutorStatus", true, reliable, 5);
    pbd::msg::ExecutorStatus m;
    m.schema_version(pbd::TopicTraits<pbd::msg::ExecutorStatus>::schema_version);
    m.robot_id("ur10");
    m.executor("executor");
    s.samples.push_back(to_raw(m));
  }
  {
    auto& s = add("system/heartbeat", "pbd::msg::ComponentHeartbeat", true, best_effort, 12);
    for (int i = 0; i < 12; ++i) {
      pbd::msg::ComponentHeartbeat m;
      m.schema_version(pbd::TopicTraits<pbd::msg::ComponentHeartbeat>::schema_version);
      m.name("component" + std::to_string(i));
      m.composition("sim_lab");
      s.samples.push_back(to_raw(m));
    }
  }
  {
    auto& s = add("system/clock", "pbd::msg::ClockTick", false, reliable, 125);
    pbd::msg::ClockTick m;
    m.schema_version(pbd::TopicTraits<pbd::msg::ClockTick>::schema_version);
    s.samples.push_back(to_raw(m));
  }
  return out;
}

struct Run {
  std::string compression;
  double seconds = 0, file_mb = 0, mb_s = 0, cpu_pct = 0;
  uint64_t published = 0, recorded = 0, dropped_reported = 0;
  double open_med_ms = 0, open_max_ms = 0, seek_med_ms = 0, seek_max_ms = 0;
  uint64_t chunks = 0;
  std::map<std::string, std::pair<uint64_t, uint64_t>> per_topic;   // published, recorded
  bool ok = false;
  std::string error;
};

Run run_one(const std::string& pbd_bin, const std::string& comp_file, const pbd::Composition& comp,
            const std::string& dir, const std::string& compression, double duration) {
  Run r;
  r.compression = compression;
  const std::string file = dir + "/bench_" + compression + ".mcap";
  std::filesystem::remove(file);
  const std::string log = dir + "/bench_" + compression + ".log";
  const pid_t pid = ::fork();
  if (pid == 0) {
    FILE* f = std::freopen(log.c_str(), "w", stdout);
    (void)f;
    ::dup2(::fileno(stdout), 2);
    ::execl(pbd_bin.c_str(), pbd_bin.c_str(), "record", "-o", file.c_str(), "--composition", comp_file.c_str(),
            "--compression", compression.c_str(), "--chunk-size", "4194304", "--depth", "200", nullptr);
    ::_exit(127);
  }
  auto domain = std::make_shared<pbd::raw::Domain>(comp, "local", "bench-record-publisher", false);
  std::vector<Stream> streams = make_streams();
  for (auto& s : streams) s.w = domain->writer(s.topic, s.type, s.keyed, s.qos, s.topic == "kinect/depth" ? 2 : 50);
  // Wait for the recorder to match every writer.
  const auto t_match = Clock::now();
  for (auto& s : streams) {
    if (!s.w->wait_matched(1, std::chrono::seconds(30))) {
      r.error = "the recorder did not match " + s.topic + " within 30 s (see " + log + ")";
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
      return r;
    }
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  (void)t_match;
  const double cpu0 = cpu_seconds(pid);
  const auto t0 = Clock::now();
  uint64_t n = 0;
  for (;;) {
    const double t = std::chrono::duration<double>(Clock::now() - t0).count();
    if (t >= duration) break;
    double next = duration;
    for (auto& s : streams) {
      while (s.next <= t) {
        pbd::raw::Sample& smp = s.samples[s.written % s.samples.size()];
        smp.source_time_ns = wall_ns();
        if (s.w->write(smp)) ++s.written;
        s.next += 1.0 / s.hz;
        ++n;
      }
      next = std::min(next, s.next);
    }
    const double sleep = next - std::chrono::duration<double>(Clock::now() - t0).count();
    if (sleep > 0) std::this_thread::sleep_for(std::chrono::duration<double>(sleep));
  }
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));   // in flight
  const double cpu1 = cpu_seconds(pid);
  ::kill(pid, SIGINT);
  int st = 0;
  ::waitpid(pid, &st, 0);
  for (auto& s : streams) s.w.reset();
  domain.reset();
  r.seconds = wall;
  r.cpu_pct = 100.0 * (cpu1 - cpu0) / wall;
  if (!WIFEXITED(st) || WEXITSTATUS(st) != 0) {
    r.error = "pbd record exited with status " + std::to_string(st) + " (see " + log + ")";
  }
  // What the file holds.
  try {
    pbd::mcap::Reader rd(file);
    r.file_mb = static_cast<double>(rd.file_size()) / 1e6;
    r.mb_s = r.file_mb / wall;
    r.chunks = rd.summary().chunk_indexes.size();
    std::map<uint16_t, std::string> topic_of;
    for (const auto& [id, c] : rd.summary().channels) topic_of[id] = c.topic;
    for (const auto& [id, cnt] : rd.summary().statistics->channel_message_counts) {
      const std::string& t = topic_of[id];
      if (t.rfind(pbd::bag::kInstanceTopicPrefix, 0) == 0) continue;
      r.per_topic[t].second = cnt;
      r.recorded += cnt;
    }
    for (const auto& m : rd.read_metadata()) {
      if (m.name != pbd::bag::kMetaDropped) continue;
      for (const auto& [t, v] : m.metadata) {
        uint64_t a = 0, b = 0;
        if (pbd::bag::parse_dropped_value(v, a, b)) r.dropped_reported += a + b;
      }
    }
    const uint64_t t_start = rd.summary().statistics->message_start_time;
    const uint64_t t_end = rd.summary().statistics->message_end_time;
    std::vector<double> open_ms, seek_ms;
    for (int i = 0; i < 20; ++i) {
      const auto a = Clock::now();
      pbd::mcap::Reader rr(file);
      const auto b = Clock::now();
      pbd::mcap::ReadOptions q;
      q.start_time = t_start + (t_end - t_start) / 2 + static_cast<uint64_t>(i) * 10'000'000ull;
      q.end_time = q.start_time + 1'000'000'000ull;
      q.topics = {"robot/state"};
      bool first = false;
      Clock::time_point c;
      try {
        rr.read_messages(q, [&](const pbd::mcap::MessageView&) {
          if (!first) {
            first = true;
            c = Clock::now();
            throw 1;   // only the time to the first message
          }
        });
      } catch (int) {
      }
      if (!first) c = Clock::now();
      open_ms.push_back(std::chrono::duration<double, std::milli>(b - a).count());
      seek_ms.push_back(std::chrono::duration<double, std::milli>(c - b).count());
    }
    r.open_med_ms = median(open_ms);
    r.open_max_ms = *std::max_element(open_ms.begin(), open_ms.end());
    r.seek_med_ms = median(seek_ms);
    r.seek_max_ms = *std::max_element(seek_ms.begin(), seek_ms.end());
    r.ok = r.error.empty();
  } catch (const std::exception& e) {
    r.error = std::string("reading ") + file + ": " + e.what();
  }
  for (const auto& s : streams) {
    r.per_topic[s.topic].first = s.written;
    r.published += s.written;
  }
  return r;
}

/// Baseline: plain write(2) of `mb_s` MB/s in 1 MiB blocks for `seconds` (what the disk takes without MCAP or DDS).
double baseline_write(const std::string& dir, double seconds) {
  const std::string f = dir + "/bench_baseline.bin";
  const int fd = ::open(f.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return 0;
  std::vector<char> block(1 << 20, 'x');
  const auto t0 = Clock::now();
  uint64_t bytes = 0;
  while (std::chrono::duration<double>(Clock::now() - t0).count() < seconds) {
    if (::write(fd, block.data(), block.size()) != static_cast<ssize_t>(block.size())) break;
    bytes += block.size();
  }
  ::fdatasync(fd);
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  ::close(fd);
  std::filesystem::remove(f);
  return static_cast<double>(bytes) / 1e6 / wall;
}

}  // namespace

int main(int argc, char** argv) {
  double duration = 600;
  std::vector<std::string> compressions{"none", "lz4", "zstd"};
  std::string dir = std::filesystem::temp_directory_path().string() + "/pbd_bench_record";
  std::string pbd_bin = PBD_CLI_DEFAULT;
  int domain = 225;
  bool keep = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--duration") duration = std::stod(next());
    else if (a == "--compressions") {
      compressions.clear();
      std::stringstream ss(next());
      std::string c;
      while (std::getline(ss, c, ',')) compressions.push_back(c);
    } else if (a == "--dir") dir = next();
    else if (a == "--domain") domain = std::stoi(next());
    else if (a == "--pbd") pbd_bin = next();
    else if (a == "--keep") keep = true;
    else if (a == "--no-depth") g_no_depth = true;
    else if (a == "--default-transport") g_default_transport = true;
    else {
      std::cerr << "usage: pbd_bench_record [--duration S (600)] [--compressions none,lz4,zstd] [--dir DIR] [--domain N (225)] [--pbd PATH] [--keep]\n";
      return 2;
    }
  }
  std::filesystem::create_directories(dir);
  // Payload rate: 500 Hz × ~0.6 KB + 30 Hz × 614 KB + the rest ≈ 18.8 MB/s uncompressed; a file per compression.
  const double rate = 500 * 700 + 30 * 614600 + 125 * 200 + 30 * 200 + 5 * 300 + 12 * 400 + 125 * 100;
  const double need = rate * duration * static_cast<double>(compressions.size()) * 1.1 + 1.2e9;
  struct statvfs vfs;
  if (::statvfs(dir.c_str(), &vfs) != 0) {
    std::cerr << "pbd_bench_record: cannot stat " << dir << "\n";
    return 1;
  }
  const double avail = static_cast<double>(vfs.f_bavail) * static_cast<double>(vfs.f_frsize);
  std::printf("pbd_bench_record: %.0f s per compression (%zu), payload %.1f MB/s; needs up to %.1f GB in %s (%s kept), %.1f GB free\n",
              duration, compressions.size(), rate / 1e6, need / 1e9, dir.c_str(), keep ? "files" : "no files", avail / 1e9);
  if (avail < need) {
    std::fprintf(stderr, "pbd_bench_record: not enough free space in %s: needs %.1f GB, %.1f GB free (use --dir or a shorter --duration)\n",
                 dir.c_str(), need / 1e9, avail / 1e9);
    return 1;
  }
  // The composition both sides join: large shared-memory segments for the 614 KB frames.
  pbd::Composition comp;
  comp.name = "bench_record";
  comp.dds.domain = domain;
  if (!g_default_transport) {
    comp.dds.transport.shm_segment_bytes = 16 << 20;
    comp.dds.transport.socket_buffer_bytes = 4 << 20;
    comp.dds.transport.async_publishing = true;   // as tests/dds/test_large.cpp: frames through a flow controller
    comp.dds.transport.flow_bytes_per_period = 64 << 20;
    comp.dds.transport.flow_period_ms = 10;
  }
  pbd::MachineSpec m;
  m.name = "local";
  m.address = "127.0.0.1";
  comp.machines.push_back(m);
  const std::string comp_file = dir + "/bench_record.yaml";
  {
    std::ofstream y(comp_file);
    y << "name: bench_record\ndds:\n  domain: " << domain << "\n  discovery: multicast\n";
    if (!g_default_transport) {
      y << "  transport: { shm_segment_bytes: " << (16 << 20) << ", socket_buffer_bytes: " << (4 << 20)
        << ", async_publishing: { bytes_per_period: " << (64 << 20) << ", period_ms: 10 } }\n";
    }
    y << "machines:\n  local: { address: 127.0.0.1 }\n"
      << "processes:\n  - name: recorder\n    machine: local\n    command: [/bin/true]\n";   // only loaded by pbd record, never launched
  }
  const double base = baseline_write(dir, 5.0);
  std::printf("baseline: write(2) + fdatasync of 1 MiB blocks: %.0f MB/s for 5 s (the disk without MCAP or DDS)\n", base);
  std::vector<Run> runs;
  for (const auto& c : compressions) {
    std::printf("recording %.0f s with %s ...\n", duration, c.c_str());
    std::fflush(stdout);
    runs.push_back(run_one(pbd_bin, comp_file, comp, dir, c, duration));
    const Run& r = runs.back();
    if (!r.error.empty()) std::printf("  error: %s\n", r.error.c_str());
    for (const auto& [t, pc] : r.per_topic) {
      std::printf("  %-18s published %9llu  recorded %9llu  missing %llu\n", t.c_str(),
                  static_cast<unsigned long long>(pc.first), static_cast<unsigned long long>(pc.second),
                  static_cast<unsigned long long>(pc.first > pc.second ? pc.first - pc.second : 0));
    }
    if (!keep) std::filesystem::remove(dir + "/bench_" + c + ".mcap");
  }
  std::printf("\n| compression | s | file MB | written MB/s | recorder CPU %% | published | recorded | missing | dropped (recorder) | chunks | open ms (median / worst) | seek ms (median / worst) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  int rc = 0;
  for (const auto& r : runs) {
    if (!r.ok) rc = 1;
    std::printf("| %s | %.0f | %.0f | %.1f | %.0f | %llu | %llu | %llu | %llu | %llu | %.2f / %.2f | %.2f / %.2f |\n",
                r.compression.c_str(), r.seconds, r.file_mb, r.mb_s, r.cpu_pct, static_cast<unsigned long long>(r.published),
                static_cast<unsigned long long>(r.recorded),
                static_cast<unsigned long long>(r.published > r.recorded ? r.published - r.recorded : 0),
                static_cast<unsigned long long>(r.dropped_reported), static_cast<unsigned long long>(r.chunks), r.open_med_ms,
                r.open_max_ms, r.seek_med_ms, r.seek_max_ms);
  }
  return rc;
}
