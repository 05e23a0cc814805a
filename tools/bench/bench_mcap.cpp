// pbd_bench_mcap: MCAP writing and reading figures of pbd::mcap for the lab's heaviest recording — 500 Hz robot
// state (~600 B) plus 30 Hz depth frames (640x480x16 bit = 614,400 B) — with no compression, lz4 and zstd.
// Prints, per compression, the median and worst over repetitions of: write throughput (MB/s of payload, wall
// clock), CPU seconds per second of recording, file size, time to open the file (footer + summary) and time of
// an indexed seek (the messages of a 1 s window in the middle of the file), next to a baseline measured in the
// same run (the same bytes written with plain write(2)).
//   pbd_bench_mcap [--seconds S] [--reps R] [--dir DIR] [--durability none|flush|sync]
#include <pbd/mcap/mcap.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fcntl.h>
#include <filesystem>
#include <random>
#include <string>
#include <sys/statvfs.h>
#include <unistd.h>
#include <vector>

using namespace pbd::mcap;

namespace {
double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
double cpu() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}
struct Stat {
  std::vector<double> v;
  double median() { std::sort(v.begin(), v.end()); return v[v.size() / 2]; }
  double worst_high() { return *std::max_element(v.begin(), v.end()); }
  double worst_low() { return *std::min_element(v.begin(), v.end()); }
};
}  // namespace

int main(int argc, char** argv) {
  double seconds = 20;
  int reps = 3;
  std::string dir = "/tmp";
  Durability durability = Durability::Flush;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&] { if (i + 1 >= argc) { std::fprintf(stderr, "%s needs a value\n", a.c_str()); std::exit(2); } return std::string(argv[++i]); };
    if (a == "--seconds") seconds = std::stod(next());
    else if (a == "--reps") reps = std::max(1, std::stoi(next()));
    else if (a == "--dir") dir = next();
    else if (a == "--durability") { std::string d = next(); durability = d == "none" ? Durability::None : d == "sync" ? Durability::FlushAndSync : Durability::Flush; }
    else { std::fprintf(stderr, "usage: pbd_bench_mcap [--seconds S] [--reps R] [--dir DIR] [--durability none|flush|sync]\n"); return 2; }
  }
  const size_t state_size = 600, frame_size = 640 * 480 * 2;
  const uint64_t n_state = uint64_t(seconds * 500), n_frames = uint64_t(seconds * 30);
  const double payload_mb = double(n_state * state_size + n_frames * frame_size) / 1e6;
  // Disk space: one file at a time, uncompressed size plus indexes, plus the baseline file.
  const double need_mb = 2.1 * payload_mb;
  struct statvfs vfs {};
  if (::statvfs(dir.c_str(), &vfs) != 0) { std::perror(dir.c_str()); return 1; }
  const double free_mb = double(vfs.f_bavail) * double(vfs.f_frsize) / 1e6;
  std::printf("pbd_bench_mcap: %.0f s of recording = %llu robot states (%zu B, 500 Hz) + %llu depth frames (%zu B, 30 Hz) = %.1f MB payload\n",
              seconds, (unsigned long long)n_state, state_size, (unsigned long long)n_frames, frame_size, payload_mb);
  std::printf("disk: needs %.0f MB in %s, %.0f MB free\n", need_mb, dir.c_str(), free_mb);
  if (free_mb < need_mb) { std::fprintf(stderr, "not enough free disk space in %s (need %.0f MB)\n", dir.c_str(), need_mb); return 1; }

  // Payloads like the real ones: robot state doubles that change slowly (plus a few counters), depth frames of a
  // smooth scene with sensor noise and invalid (0) pixels. A few variants so that frames differ.
  std::mt19937 rng(1);
  std::vector<std::vector<uint8_t>> states(64, std::vector<uint8_t>(state_size));
  for (size_t k = 0; k < states.size(); ++k) {
    for (size_t j = 0; j + 8 <= state_size; j += 8) {
      double d = std::sin(0.01 * double(k) + double(j)) * 1.5 + 1e-6 * double(rng() % 1000);
      std::memcpy(states[k].data() + j, &d, 8);
    }
  }
  std::vector<std::vector<uint8_t>> frames(8, std::vector<uint8_t>(frame_size));
  for (size_t k = 0; k < frames.size(); ++k) {
    auto* px = reinterpret_cast<uint16_t*>(frames[k].data());
    for (int y = 0; y < 480; ++y)
      for (int x = 0; x < 640; ++x) {
        int d = 1200 + int(400 * std::sin(x / 90.0 + double(k) * 0.1) + 300 * std::cos(y / 70.0)) + int(rng() % 7) - 3;
        px[y * 640 + x] = (rng() % 50 == 0) ? 0 : uint16_t(d);
      }
  }
  auto write_all = [&](auto&& emit) {
    // the interleaved schedule: 500 Hz states, a frame every 1/30 s
    uint64_t fi = 0;
    for (uint64_t i = 0; i < n_state; ++i) {
      const uint64_t t = 1'700'000'000'000'000'000ull + i * 2'000'000ull;
      emit(0, uint32_t(i), t, states[i % states.size()]);
      while (fi < n_frames && fi * 1'000'000'000ull / 30 <= i * 2'000'000ull) {
        emit(1, uint32_t(fi), 1'700'000'000'000'000'000ull + fi * 1'000'000'000ull / 30, frames[fi % frames.size()]);
        ++fi;
      }
    }
  };

  // Baseline: the same payload bytes with plain write(2) of each message.
  Stat base_mbs;
  const std::string bpath = dir + "/pbd_bench_mcap_baseline.bin";
  for (int r = 0; r < reps; ++r) {
    int fd = ::open(bpath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const double t0 = now();
    write_all([&](int, uint32_t, uint64_t, const std::vector<uint8_t>& d) {
      if (::write(fd, d.data(), d.size()) != ssize_t(d.size())) std::abort();
    });
    if (durability == Durability::FlushAndSync) ::fdatasync(fd);
    ::close(fd);
    base_mbs.v.push_back(payload_mb / (now() - t0));
  }
  ::unlink(bpath.c_str());
  std::printf("\nbaseline write(2) of the payloads: %.0f MB/s median (%.0f worst)\n", base_mbs.median(), base_mbs.worst_low());
  std::printf("\n| compression | write MB/s median (worst) | CPU s per s recorded | file MB | ratio | open ms median (worst) | seek 1 s window ms median (worst) | full indexed read MB/s |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|\n");
  for (Compression c : {Compression::None, Compression::Lz4, Compression::Zstd}) {
    Stat mbs, cpus, open_ms, seek_ms, read_mbs;
    double file_mb = 0;
    const std::string path = dir + "/pbd_bench_mcap.mcap";
    for (int r = 0; r < reps; ++r) {
      WriterOptions o;
      o.compression = c;
      o.durability = durability;
      o.chunk_size = 4 << 20;
      const double t0 = now(), c0 = cpu();
      {
        Writer w(path, o);
        uint16_t ch[2] = {w.add_channel(w.add_schema("pbd::msg::RobotState", "omgidl", std::string("struct RobotState {};")), "robot/state", "cdr"),
                          w.add_channel(w.add_schema("pbd::msg::DepthFrame", "omgidl", std::string("struct DepthFrame {};")), "kinect/depth", "cdr")};
        write_all([&](int k, uint32_t seq, uint64_t t, const std::vector<uint8_t>& d) { w.add_message(ch[k], seq, t, t, d.data(), d.size()); });
        w.close();
      }
      const double wall = now() - t0, cpu_s = cpu() - c0;
      mbs.v.push_back(payload_mb / wall);
      cpus.v.push_back(cpu_s / seconds);
      file_mb = double(std::filesystem::file_size(path)) / 1e6;
      // open, seek and read
      const double o0 = now();
      Reader rd(path);
      open_ms.v.push_back(1e3 * (now() - o0));
      ReadOptions q;
      q.start_time = 1'700'000'000'000'000'000ull + uint64_t(seconds / 2 * 1e9);
      q.end_time = q.start_time + 1'000'000'000ull;
      uint64_t got = 0;
      const double s0 = now();
      rd.read_messages(q, [&](const MessageView&) { ++got; });
      seek_ms.v.push_back(1e3 * (now() - s0));
      if (got != 500 + 30 && got != 500 + 31 && got != 500 + 29) std::fprintf(stderr, "seek read %llu messages\n", (unsigned long long)got);
      uint64_t bytes = 0;
      const double f0 = now();
      rd.read_messages({}, [&](const MessageView& m) { bytes += m.size; });
      read_mbs.v.push_back(double(bytes) / 1e6 / (now() - f0));
    }
    ::unlink(path.c_str());
    std::printf("| %s | %.0f (%.0f) | %.3f (%.3f) | %.1f | %.2f | %.2f (%.2f) | %.1f (%.1f) | %.0f |\n",
                c == Compression::None ? "none" : compression_name(c), mbs.median(), mbs.worst_low(), cpus.median(), cpus.worst_high(),
                file_mb, payload_mb / file_mb, open_ms.median(), open_ms.worst_high(), seek_ms.median(), seek_ms.worst_high(), read_mbs.median());
  }
  std::printf("\n(the recording's real-time rate is %.1f MB/s of payload; durability %s; %d repetitions)\n", payload_mb / seconds,
              durability == Durability::None ? "none" : durability == Durability::Flush ? "flush per chunk" : "flush+fdatasync per chunk", reps);
  return 0;
}
