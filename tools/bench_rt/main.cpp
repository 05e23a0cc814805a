// pbd_bench_rt — round trip of the state→command hop through the pbd runtime and through bare Fast DDS,
// in one process, in two processes, and across two network namespaces (root only). Prints a Markdown
// table with the runtime/bare ratio per scenario. See tools/bench_rt/README.md.
//
//   pbd_bench_rt [--samples N] [--warmup N] [--scenarios same,procs,netns,security] [--domain-base D]
//   (internal) pbd_bench_rt --child ping|respond --impl bare|runtime --domain D [--samples N --warmup N]
#include "bench.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <thread>

using namespace pbd::bench;
using namespace std::chrono_literals;

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

std::string self_exe() {
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return "pbd_bench_rt";
  buf[n] = '\0';
  return buf;
}

// --- child processes ---------------------------------------------------------------------------------

struct Proc {
  pid_t pid = -1;
  std::string out;   ///< file with its stdout+stderr
};

Proc spawn(const std::vector<std::string>& argv, const std::string& out) {
  Proc p;
  p.out = out;
  p.pid = fork();
  if (p.pid == 0) {
    setpgid(0, 0);
    const int fd = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      close(fd);
    }
    std::vector<char*> a;
    for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    execvp(a[0], a.data());
    _exit(127);
  }
  return p;
}

/// Waits at most `timeout` for the exit; kills the process group after it. Returns the exit status or -1.
int finish(Proc& p, std::chrono::milliseconds timeout, int first_signal = 0) {
  if (p.pid <= 0) return -1;
  if (first_signal != 0) kill(p.pid, first_signal);
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int status = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    if (waitpid(p.pid, &status, WNOHANG) == p.pid) {
      kill(-p.pid, SIGKILL);   // anything it left in its group
      p.pid = -1;
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    std::this_thread::sleep_for(10ms);
  }
  kill(-p.pid, SIGKILL);
  kill(p.pid, SIGKILL);
  waitpid(p.pid, &status, 0);
  p.pid = -1;
  return -1;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

int sh(const std::string& cmd) {
  const int r = std::system((cmd + " >/dev/null 2>&1").c_str());
  return WIFEXITED(r) ? WEXITSTATUS(r) : -1;
}

// --- network namespaces (two "machines" joined by a veth pair; only addresses inside them) -----------

struct Netns {
  std::string a, b, va, vb, addr_a = "10.201.250.1", addr_b = "10.201.250.2";
  bool ok = false;
  std::string error;
  Netns() {
    const std::string tag = std::to_string(getpid());
    a = "pbdbench-" + tag + "-a";
    b = "pbdbench-" + tag + "-b";
    va = "pbb" + std::to_string(getpid() % 10000000) + "a";
    vb = "pbb" + std::to_string(getpid() % 10000000) + "b";
    const std::vector<std::string> steps = {
        "ip netns add " + a, "ip netns add " + b,
        "ip -n " + a + " link add " + va + " type veth peer name " + vb + " netns " + b,
        "ip -n " + a + " addr add " + addr_a + "/24 dev " + va, "ip -n " + b + " addr add " + addr_b + "/24 dev " + vb,
        "ip -n " + a + " link set lo up", "ip -n " + b + " link set lo up",
        "ip -n " + a + " link set " + va + " up", "ip -n " + b + " link set " + vb + " up",
        "ip -n " + a + " route add 224.0.0.0/4 dev " + va, "ip -n " + b + " route add 224.0.0.0/4 dev " + vb};
    for (const auto& s : steps) {
      if (sh(s) != 0) {
        error = "failed: " + s;
        return;
      }
    }
    ok = true;
  }
  ~Netns() {
    for (const auto& ns : {a, b}) {
      sh("for p in $(ip netns pids " + ns + "); do kill -9 $p; done");
      sh("ip netns delete " + ns);
    }
  }
};

// --- scenarios ---------------------------------------------------------------------------------------

std::vector<std::string> child_args(const std::string& role, const std::string& impl, int domain, const PingOptions& o) {
  return {self_exe(), "--child", role, "--impl", impl, "--domain", std::to_string(domain), "--samples",
          std::to_string(o.samples), "--warmup", std::to_string(o.warmup)};
}

std::vector<std::string> in_ns(const std::string& ns, std::vector<std::string> argv) {
  std::vector<std::string> out = {"ip", "netns", "exec", ns};
  out.insert(out.end(), argv.begin(), argv.end());
  return out;
}

std::chrono::milliseconds ping_bound(const PingOptions& o) {
  // generous: 10 ms per round trip worst case plus discovery
  return std::chrono::milliseconds(30000 + 10 * static_cast<long>(o.samples + o.warmup));
}

Stats same_process(const std::string& impl, const PingOptions& o) {
  PingOptions oi = o;
  oi.inline_delivery = impl == "inline";
  return impl == "bare" ? bare_same_process(oi) : runtime_same_process(oi);
}

Stats two_processes(const std::string& impl, const PingOptions& o, const std::string& tmp) {
  Proc resp = spawn(child_args("respond", impl, o.domain, o), tmp + "/respond-" + impl + ".log");
  PingOptions oi = o;
  oi.inline_delivery = impl == "inline";
  Stats s = impl == "bare" ? bare_ping(oi) : runtime_ping(oi);
  const int rc = finish(resp, 10000ms, SIGTERM);
  if (rc != 0 && s.ok) std::cerr << "note: responder exited with " << rc << ":\n" << slurp(resp.out) << "\n";
  return s;
}

Stats two_namespaces(const std::string& impl, const PingOptions& o, const std::string& tmp, const Netns& ns) {
  Proc resp = spawn(in_ns(ns.b, child_args("respond", impl, o.domain, o)), tmp + "/ns-respond-" + impl + ".log");
  Proc ping = spawn(in_ns(ns.a, child_args("ping", impl, o.domain, o)), tmp + "/ns-ping-" + impl + ".log");
  const int rc = finish(ping, ping_bound(o));
  finish(resp, 10000ms, SIGTERM);
  Stats s = from_line(slurp(ping.out));
  if (rc != 0 && s.ok) {
    s.ok = false;
    s.error = "pinger exited with " + std::to_string(rc);
  }
  if (!s.ok) std::cerr << "pinger output (" << impl << ", netns):\n" << slurp(ping.out) << "\nresponder:\n" << slurp(resp.out) << "\n";
  return s;
}

std::string fmt(double v, int prec = 1) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(prec) << v;
  return o.str();
}

std::string cell(const Stats& s, double Stats::*f) { return s.ok ? fmt(s.*f) : "—"; }
std::string ratio(const Stats& rt, const Stats& bare, double Stats::*f) {
  return rt.ok && bare.ok && bare.*f > 0 ? fmt(rt.*f / (bare.*f), 2) : "—";
}

int run_child(const std::map<std::string, std::string>& a, const PingOptions& o) {
  const std::string role = a.at("--child");
  const std::string impl = a.count("--impl") ? a.at("--impl") : "bare";
  PingOptions oc = o;
  oc.inline_delivery = impl == "inline";
  signal(SIGTERM, on_signal);
  signal(SIGINT, on_signal);
  if (role == "respond") {
    // bounded lifetime even if the parent dies without telling us
    std::thread guard([] {
      for (int i = 0; i < 600 && !g_stop; ++i) std::this_thread::sleep_for(100ms);
      g_stop = true;
    });
    if (impl == "bare") bare_respond(o.domain, g_stop);
    else runtime_respond(o.domain, g_stop, oc.inline_delivery);
    guard.join();
    return 0;
  }
  if (role == "ping") {
    const Stats s = impl == "bare" ? bare_ping(oc) : runtime_ping(oc);
    std::cout << to_line(s) << std::endl;
    return s.ok ? 0 : 1;
  }
  std::cerr << "unknown --child role " << role << "\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::map<std::string, std::string> a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (k == "-h" || k == "--help") {
      std::cout << "usage: pbd_bench_rt [--samples N(10000)] [--warmup N(1000)] [--scenarios same,procs,netns,security] "
                   "[--domain-base D(220)] [--security-domain D(166)]\n";
      return 0;
    }
    if (i + 1 >= argc) {
      std::cerr << "pbd_bench_rt: " << k << " needs a value\n";
      return 2;
    }
    a[k] = argv[++i];
  }
  PingOptions o;
  try {
    if (a.count("--samples")) o.samples = std::stoul(a["--samples"]);
    if (a.count("--warmup")) o.warmup = std::stoul(a["--warmup"]);
    if (a.count("--domain")) o.domain = std::stoi(a["--domain"]);
  } catch (const std::exception&) {
    std::cerr << "pbd_bench_rt: bad number\n";
    return 2;
  }
  if (a.count("--child")) return run_child(a, o);

  const int base = a.count("--domain-base") ? std::stoi(a["--domain-base"]) : 220;
  const std::string scen = a.count("--scenarios") ? a["--scenarios"] : "same,procs,netns,security";
  char tmpl[] = "/tmp/pbd_bench_rt-XXXXXX";
  const std::string tmp = mkdtemp(tmpl) ? tmpl : "/tmp";
  sh("fastdds shm clean");

  struct Row {
    std::string name;
    Stats bare, inl, rt;   // bare Fast DDS, runtime with inline delivery, runtime queued (the default)
    std::string note;
  };
  std::vector<Row> rows;
  int domain = base;
  auto run_both = [&](const std::string& name, auto&& fn) {
    Row r{name, {}, {}, {}, ""};
    for (const std::string impl : {"bare", "inline", "runtime"}) {
      PingOptions oi = o;
      oi.domain = domain++;
      std::cerr << "running " << name << " / " << impl << " (domain " << oi.domain << ") ..." << std::endl;
      Stats s;
      try {
        s = fn(impl, oi);
      } catch (const std::exception& e) {
        s.ok = false;
        s.error = e.what();
      }
      if (!s.ok) std::cerr << "  failed: " << s.error << "\n";
      (impl == "bare" ? r.bare : impl == "inline" ? r.inl : r.rt) = s;
    }
    rows.push_back(r);
  };

  if (scen.find("same") != std::string::npos) run_both("same process", same_process);
  if (scen.find("procs") != std::string::npos)
    run_both("two processes", [&](const std::string& i, const PingOptions& oi) { return two_processes(i, oi, tmp); });
  if (scen.find("netns") != std::string::npos) {
    if (geteuid() != 0 || sh("ip netns list") != 0) {
      rows.push_back({"two network namespaces", {}, {}, {}, "skipped: needs root and `ip netns`"});
      std::cerr << "two network namespaces: skipped (needs root and `ip netns`)\n";
    } else {
      Netns ns;
      if (!ns.ok) {
        rows.push_back({"two network namespaces", {}, {}, {}, "skipped: " + ns.error});
      } else {
        run_both("two network namespaces (veth, UDP)",
                 [&](const std::string& i, const PingOptions& oi) { return two_namespaces(i, oi, tmp, ns); });
      }
    }
  }
  // DDS-Security rows: the two-process runtime (inline delivery) with security off, sign and encrypt, and the
  // discovery time of two participants, in the same run. Domains 166..168 (issue 14's range).
  struct SecRow {
    std::string mode;
    Stats st;
    std::vector<double> disc;
    std::string error;
  };
  std::vector<SecRow> sec_rows;
  if (scen.find("security") != std::string::npos) {
    int d = a.count("--security-domain") ? std::stoi(a["--security-domain"]) : 166;
    for (const std::string mode : {"off", "sign", "encrypt"}) {
      SecRow r{mode, {}, {}, ""};
      PingOptions oi = o;
      oi.domain = d++;
      const std::string keys = tmp + "/keys-" + std::to_string(oi.domain);
      std::cerr << "running two processes / inline, security " << mode << " (domain " << oi.domain << ") ..." << std::endl;
      try {
        if (mode == "off") {
          unsetenv("PBD_BENCH_SECURITY");
          unsetenv("PBD_BENCH_KEYSTORE");
        } else {
          setenv("PBD_BENCH_SECURITY", mode.c_str(), 1);
          setenv("PBD_BENCH_KEYSTORE", keys.c_str(), 1);
          make_bench_keys(oi.domain, keys);
        }
        r.st = two_processes("inline", oi, tmp);
        r.disc = discovery_ms(oi.domain, 7);
      } catch (const std::exception& e) {
        r.error = e.what();
      }
      if (!r.st.ok) std::cerr << "  failed: " << r.st.error << " " << r.error << "\n";
      sec_rows.push_back(r);
    }
    unsetenv("PBD_BENCH_SECURITY");
    unsetenv("PBD_BENCH_KEYSTORE");
  }
  sh("rm -rf " + tmp);

  std::cout << "\nstate→command round trip, RobotState → TwistCommand, best-effort keep-last 1, " << o.samples
            << " samples after " << o.warmup << " warm-up round trips; µs\n\n";
  std::cout << "runtime inline: inputs declared `.inline_delivery()` (run on the receiving thread when the component is "
               "idle); runtime queued: the default (every sample through the component's executor thread)\n\n";
  std::cout << "| scenario | bare median | bare p99 | bare worst | inline median | inline p99 | inline worst | queued median | "
               "queued p99 | queued worst | inline/bare median | inline/bare p99 | queued/bare median | lost (bare/inline/queued) |\n";
  std::cout << "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  bool all_ok = true;
  for (const auto& r : rows) {
    if (!r.note.empty()) {
      std::cout << "| " << r.name << " | " << r.note << " | | | | | | | | | | | | |\n";
      continue;
    }
    all_ok = all_ok && r.bare.ok && r.rt.ok && r.inl.ok;
    std::cout << "| " << r.name << " | " << cell(r.bare, &Stats::median_us) << " | " << cell(r.bare, &Stats::p99_us) << " | "
              << cell(r.bare, &Stats::worst_us) << " | " << cell(r.inl, &Stats::median_us) << " | "
              << cell(r.inl, &Stats::p99_us) << " | " << cell(r.inl, &Stats::worst_us) << " | "
              << cell(r.rt, &Stats::median_us) << " | " << cell(r.rt, &Stats::p99_us) << " | "
              << cell(r.rt, &Stats::worst_us) << " | " << ratio(r.inl, r.bare, &Stats::median_us) << " | "
              << ratio(r.inl, r.bare, &Stats::p99_us) << " | " << ratio(r.rt, r.bare, &Stats::median_us) << " | "
              << r.bare.lost << "/" << r.inl.lost << "/" << r.rt.lost << " |\n";
  }
  if (!sec_rows.empty()) {
    std::cout << "\nDDS-Security (composition `security:`, robot/* and every other topic protected as the row says): two "
                 "processes, runtime inline; round trip µs; discovery ms from creating two participants to a matched "
                 "writer and reader (7 runs)\n\n";
    std::cout << "| security | median | p99 | worst | median/off | lost | discovery median | discovery worst |\n";
    std::cout << "|---|---:|---:|---:|---:|---:|---:|---:|\n";
    const Stats& off = sec_rows.front().st;
    for (auto& r : sec_rows) {
      std::vector<double> d = r.disc;
      std::sort(d.begin(), d.end());
      const bool disc_ok = !d.empty() && d.front() >= 0;
      all_ok = all_ok && r.st.ok && disc_ok;
      std::cout << "| " << r.mode << " | " << cell(r.st, &Stats::median_us) << " | " << cell(r.st, &Stats::p99_us) << " | "
                << cell(r.st, &Stats::worst_us) << " | " << ratio(r.st, off, &Stats::median_us) << " | " << r.st.lost << " | "
                << (disc_ok ? fmt(d[d.size() / 2]) : "—") << " | " << (disc_ok ? fmt(d.back()) : "—") << " |\n";
      if (!r.st.ok) std::cout << "\nsecurity " << r.mode << " failed: " << r.st.error << " " << r.error << "\n";
    }
  }
  for (const auto& r : rows) {
    if (!r.bare.ok && r.note.empty()) std::cout << "\n" << r.name << " bare failed: " << r.bare.error << "\n";
    if (!r.inl.ok && r.note.empty()) std::cout << "\n" << r.name << " runtime inline failed: " << r.inl.error << "\n";
    if (!r.rt.ok && r.note.empty()) std::cout << "\n" << r.name << " runtime queued failed: " << r.rt.error << "\n";
  }
  return all_ok ? 0 : 1;
}
