// pbd_bench_frames — large frames through the component runtime: depth_frame_source → depth_frame_sink,
// run by the real `pbd launch`, 640x480 uint16 DepthFrames (614 KB of CDR) at 30 Hz; in one process, two
// processes on one host and two network namespaces joined by a veth pair (root; like two hosts), with the
// reliable profile (pbd.large_frame_reliable) and the declared best-effort keep-last 1, with Fast DDS's
// default transports and with the tuned dds.transport settings. Baseline in the same run: a 1 KB frame
// (16x32 px) through the same composition. Figures per row: frames/s at the sink, loss (frames sent and
// never received), latency (sink callback − source timestamp; one host's clock) p50/p99/max, CPU of every
// process of the run (getrusage RUSAGE_CHILDREN around the launchers, which reap their containers).
// Method and figures: tools/bench_frames/README.md, docs/benchmarks.md.
#include "composition_run.hpp"

#include <sys/resource.h>

#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <iostream>
#include <sstream>
#include <thread>

using namespace pbd::itest;

namespace {

struct Options {
  int64_t frames = 300;          // frames per run
  double rate_hz = 30;
  int domain_base = 225;         // 225..229 (tests/README.md: 220..229 are the benchmarks')
  std::set<std::string> cases = {"same", "procs", "netns"};
};

struct Case {
  std::string placement;         // "same", "procs", "netns"
  std::string transport_label;   // what the row calls the settings
  std::string transport;         // the dds.transport map ("" = Fast DDS defaults)
  bool reliable = true;
  int width = 640, height = 480;
};

struct Result {
  bool ran = false;
  std::string why;               // not ran / failed: why
  int64_t sent = 0, received = 0, missing = 0, gaps = 0, first_seq = 0, lost = 0, dropped = 0, corrupt = 0;
  double rate_hz = 0, p50 = 0, p99 = 0, max = 0;
  double cpu_s = 0, wall_s = 0;
};

std::map<std::string, std::string> load_kv(const std::string& path) {
  std::map<std::string, std::string> v;
  const std::string text = read_file(path);
  if (text.empty()) return v;
  try {
    for (const auto& kv : YAML::Load(text)) v[kv.first.as<std::string>()] = kv.second.as<std::string>();
  } catch (const std::exception&) {
    v.clear();
  }
  return v;
}

double children_cpu_s() {
  rusage u{};
  getrusage(RUSAGE_CHILDREN, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

Result run_case(const Case& c, const Options& o, int domain, const TempDir& dir, int index, const NetnsPair* net) {
  Result r;
  const std::string tag = "run" + std::to_string(index);
  const std::string sink = dir / (tag + "-sink.yaml"), source = dir / (tag + "-source.yaml");
  std::ostringstream rate;
  rate << o.rate_hz;
  std::string consumer;
  if (c.placement != "same") {
    consumer = std::string("  - name: consumer\n    machine: ") + (c.placement == "netns" ? "beta" : "alpha") +
               "\n    restart: never\n    components:";
  }
  const std::map<std::string, std::string> vars = {
      {"DOMAIN", std::to_string(domain)},
      {"QOS_FILE", PBD_BENCH_QOS},
      {"TRANSPORT", c.transport.empty() ? "" : ", transport: " + c.transport},
      {"ADDR_A", net ? net->addr_a() : "127.0.0.1"},
      {"ADDR_B", net ? net->addr_b() : "127.0.0.1"},
      {"TOPIC", "bench/" + unique_tag() + "/depth"},
      {"SOURCE_QOS", c.reliable ? "qos: { out: pbd.large_frame_reliable.writer }, " : ""},
      {"SINK_QOS", c.reliable ? "qos: { in: pbd.large_frame_reliable.reader }, " : ""},
      {"COUNT", std::to_string(o.frames)},
      {"SEED", "1"},
      {"RATE", rate.str()},
      {"WIDTH", std::to_string(c.width)},
      {"HEIGHT", std::to_string(c.height)},
      {"SOURCE_REPORT", source},
      {"REPORT", sink},
      {"CONSUMER", consumer}};
  const std::string file = make_composition(dir, "frames.yaml.in", tag + ".yaml", vars);
  const double cpu0 = children_cpu_s();
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<Child> launchers;
  if (c.placement == "netns") {
    launchers.push_back(launch(file, "beta", dir / (tag + "-beta.log"), net->ns_b()));
    launchers.push_back(launch(file, "alpha", dir / (tag + "-alpha.log"), net->ns_a()));
  } else {
    launchers.push_back(launch(file, "", dir / (tag + ".log")));
  }
  const auto bound = std::chrono::milliseconds(60000 + static_cast<int64_t>(2000.0 * static_cast<double>(o.frames) / o.rate_hz));
  const bool sent = poll_until(bound, [&] { return load_kv(source)["done"] == "true"; }, 100ms);
  if (sent && c.reliable) {
    poll_until(20000ms, [&] { return load_kv(sink)["complete"] == "true"; }, 100ms);
  } else if (sent) {
    std::this_thread::sleep_for(1000ms);   // best-effort: what is still on its way
  }
  for (auto& l : launchers) {
    if (l.stop(10000ms) != std::optional<int>(0)) r.why = "launcher exit not clean (" + l.log_file() + ")";
  }
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.cpu_s = children_cpu_s() - cpu0;
  auto s = load_kv(source), k = load_kv(sink);
  if (!sent || s.empty() || k.empty()) {
    r.why = !sent ? "the source did not finish (see " + dir.path() + ")" : "no report";
    return r;
  }
  auto num = [](std::map<std::string, std::string>& m, const char* key) { return m.count(key) ? std::stod(m[key]) : 0.0; };
  r.ran = true;
  r.sent = static_cast<int64_t>(num(s, "sent"));
  r.received = static_cast<int64_t>(num(k, "ok"));
  r.missing = static_cast<int64_t>(num(k, "missing"));
  r.gaps = static_cast<int64_t>(num(k, "gaps"));
  r.first_seq = static_cast<int64_t>(num(k, "first_seq"));
  r.lost = static_cast<int64_t>(num(k, "lost"));
  r.dropped = static_cast<int64_t>(num(k, "dropped"));
  r.corrupt = static_cast<int64_t>(num(k, "corrupt"));
  r.rate_hz = num(k, "rate_hz");
  r.p50 = num(k, "latency_p50_ms");
  r.p99 = num(k, "latency_p99_ms");
  r.max = num(k, "latency_max_ms");
  return r;
}

std::string fmt(double v, int prec = 1) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  bool keep = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "pbd_bench_frames: " << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--frames") {
      o.frames = std::stoll(next());
    } else if (a == "--rate") {
      o.rate_hz = std::stod(next());
    } else if (a == "--domain-base") {
      o.domain_base = std::stoi(next());
    } else if (a == "--cases") {
      o.cases.clear();
      std::stringstream ss(next());
      for (std::string c; std::getline(ss, c, ',');) o.cases.insert(c);
    } else if (a == "--keep") {
      keep = true;
    } else {
      std::cerr << "usage: pbd_bench_frames [--frames N (300)] [--rate HZ (30)] [--cases same,procs,netns] "
                   "[--domain-base D (225; uses D..D+4)] [--keep]\n";
      return a == "--help" ? 0 : 2;
    }
  }
  if (o.frames < 10 || o.rate_hz <= 0 || o.domain_base < 0 || o.domain_base + 4 > 232) {
    std::cerr << "pbd_bench_frames: --frames >= 10, --rate > 0, --domain-base 0..228\n";
    return 2;
  }
  if (keep) setenv("PBD_ITEST_KEEP", "1", 1);
  const std::string tuned_procs = "{ shm_segment_bytes: 8388608 }";
  const std::string tuned_net = "{ socket_buffer_bytes: 4194304 }";
  const std::string tuned_net_async = "{ socket_buffer_bytes: 4194304, async_publishing: { bytes_per_period: 1048576, period_ms: 10 } }";
  std::vector<Case> cases;
  auto add = [&](const std::string& p, const std::string& label, const std::string& t) {
    for (bool rel : {true, false}) cases.push_back({p, label, t, rel, 640, 480});
  };
  auto baseline = [&](const std::string& p) {
    for (bool rel : {true, false}) cases.push_back({p, "defaults, 1 KB frame (baseline)", "", rel, 32, 16});
  };
  if (o.cases.count("same")) {
    baseline("same");
    add("same", "defaults", "");
  }
  if (o.cases.count("procs")) {
    baseline("procs");
    add("procs", "defaults", "");
    add("procs", "shm_segment_bytes 8 MiB", tuned_procs);
    add("procs", "UDP only, socket buffers 4 MiB", "{ shared_memory: false, socket_buffer_bytes: 4194304 }");
  }
  std::unique_ptr<NetnsPair> net;
  std::string net_skip;
  if (o.cases.count("netns")) {
    net_skip = NetnsPair::unavailable_reason();
    if (net_skip.empty()) {
      net = std::make_unique<NetnsPair>(240);
      if (!net->ok()) net_skip = net->error();
    }
    baseline("netns");
    add("netns", "defaults", "");
    add("netns", "socket buffers 4 MiB", tuned_net);
    add("netns", "socket buffers 4 MiB + async, 100 MB/s flow controller", tuned_net_async);
  }
  shm_clean();
  TempDir dir("pbd-bench-frames");
  const char* where[] = {"same", "procs", "netns"};
  const char* names[] = {"one process", "two processes", "two network namespaces"};
  std::cout << "pbd_bench_frames: " << o.frames << " frames per run at " << o.rate_hz << " Hz, 640x480 uint16 DepthFrame "
            << "(614 KB of CDR) unless the row says 1 KB; latency = sink callback - source timestamp [ms]; CPU = all "
               "processes of the run (launchers + containers, user + system), % of one core over the run's wall time; first seq: "
               "the lowest seq received (the frames before it were sent before the reader side knew the writer); gaps: frames "
               "missing between the first and the last received (lost on the way)\n\n"
            << "| case | dds.transport | QoS | frames/s | sent | received | loss % | first seq | gaps | lost (runtime) | dropped | p50 ms | p99 ms | max ms | CPU s | CPU % |\n"
            << "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  int failures = 0, index = 0;
  for (const Case& c : cases) {
    const int i = index++;
    const std::string name = names[std::find(std::begin(where), std::end(where), c.placement) - std::begin(where)];
    const std::string qos = c.reliable ? "reliable" : "best-effort";
    if (c.placement == "netns" && !net_skip.empty()) {
      std::cout << "| " << name << " | " << c.transport_label << " | " << qos << " | skipped: " << net_skip << " |\n";
      continue;
    }
    shm_clean();
    const Result r = run_case(c, o, o.domain_base + i % 5, dir, i, net.get());
    if (!r.ran) {
      ++failures;
      std::cout << "| " << name << " | " << c.transport_label << " | " << qos << " | failed: " << r.why << " |\n" << std::flush;
      continue;
    }
    const double loss = r.sent > 0 ? 100.0 * static_cast<double>(r.sent - r.received) / static_cast<double>(r.sent) : 0;
    std::cout << "| " << name << " | " << c.transport_label << " | " << qos << " | " << fmt(r.rate_hz) << " | " << r.sent << " | "
              << r.received << " | " << fmt(loss) << " | " << r.first_seq << " | " << r.gaps << " | " << r.lost << " | " << r.dropped << " | " << fmt(r.p50, 2) << " | "
              << fmt(r.p99, 2) << " | " << fmt(r.max, 2) << " | " << fmt(r.cpu_s, 2) << " | "
              << fmt(100.0 * r.cpu_s / r.wall_s) << " |" << (r.corrupt ? " CORRUPT " + std::to_string(r.corrupt) : "")
              << (r.why.empty() ? "" : " (" + r.why + ")") << "\n"
              << std::flush;
    if (r.corrupt > 0) ++failures;
  }
  return failures == 0 ? 0 : 1;
}
