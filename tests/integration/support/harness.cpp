// pbd integration tests — harness implementation (POSIX: fork/exec, /proc, `ip netns`).
#include "harness.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#ifndef PBD_ITEST_PBD_CLI
#error "PBD_ITEST_PBD_CLI must be defined by the build"
#endif

namespace fs = std::filesystem;

namespace pbd::itest {

std::string pbd_cli() { return PBD_ITEST_PBD_CLI; }
std::string build_dir() { return PBD_ITEST_BUILD_DIR; }
std::string source_dir() { return PBD_ITEST_SOURCE_DIR; }
std::string cmake_program() { return PBD_ITEST_CMAKE; }

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "";
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error("cannot write " + path);
  out << text;
}

bool file_exists(const std::string& path) {
  std::error_code ec;
  return fs::exists(path, ec);
}

std::string render(const std::string& text, const std::map<std::string, std::string>& vars) {
  std::string out;
  out.reserve(text.size());
  size_t i = 0;
  while (i < text.size()) {
    const size_t a = text.find('@', i);
    if (a == std::string::npos) {
      out.append(text, i, std::string::npos);
      break;
    }
    const size_t b = text.find('@', a + 1);
    if (b == std::string::npos) {
      out.append(text, i, std::string::npos);
      break;
    }
    const std::string key = text.substr(a + 1, b - a - 1);
    const bool is_key = !key.empty() && key.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_") == std::string::npos;
    if (!is_key) {   // a lone '@' (e.g. in a comment): keep it and go on after it
      out.append(text, i, a + 1 - i);
      i = a + 1;
      continue;
    }
    const auto it = vars.find(key);
    if (it == vars.end()) throw std::runtime_error("template: no value for @" + key + "@");
    out.append(text, i, a - i);
    out += it->second;
    i = b + 1;
  }
  return out;
}

bool poll_until(std::chrono::milliseconds timeout, const std::function<bool()>& done,
                std::chrono::milliseconds interval) {
  const auto deadline = Clock::now() + timeout;
  while (true) {
    if (done()) return true;
    if (Clock::now() >= deadline) return done();
    std::this_thread::sleep_for(interval);
  }
}

bool is_root() { return geteuid() == 0; }

// ---------------------------------------------------------------------------------------------------
// DomainLease

static const char* kDomainDir = "/tmp/pbd-itest-domains";

// inherit: the children keep the lock too (not O_CLOEXEC), so a process that outlived its test keeps its
// domain leased and no later run joins it.
static int lock_file(const std::string& path, bool wait, bool inherit) {
  const int fd = open(path.c_str(), O_RDWR | O_CREAT | (inherit ? 0 : O_CLOEXEC), 0666);
  if (fd < 0) return -1;
  if (flock(fd, LOCK_EX | (wait ? 0 : LOCK_NB)) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

DomainLease::DomainLease() {
  mkdir(kDomainDir, 0777);
  constexpr int n = kLast - kFirst + 1;
  int start = 0;
  {  // the rotating start, under its own lock (bounded: flock waits only for another lease's few syscalls)
    const std::string counter = std::string(kDomainDir) + "/next";
    const int cfd = lock_file(counter + ".lock", true, false);
    const std::string text = read_file(counter);
    start = text.empty() ? static_cast<int>(getpid() % n) : static_cast<int>(std::strtol(text.c_str(), nullptr, 10) % n);
    if (start < 0) start = 0;
    write_file(counter, std::to_string((start + 1) % n));
    if (cfd >= 0) close(cfd);
  }
  for (int i = 0; i < n; ++i) {
    const int d = kFirst + (start + i) % n;
    const int fd = lock_file(std::string(kDomainDir) + "/" + std::to_string(d) + ".lock", false, true);
    if (fd >= 0) {
      domain_ = d;
      fd_ = fd;
      return;
    }
  }
  throw std::runtime_error("DomainLease: every DDS domain " + std::to_string(kFirst) + ".." + std::to_string(kLast) +
                           " is leased by other test runs");
}

DomainLease::~DomainLease() {
  if (fd_ >= 0) close(fd_);   // releases the flock
}

std::string unique_tag() {
  static std::atomic<int> counter{0};
  return std::to_string(getpid()) + "_" + std::to_string(counter++);
}

// ---------------------------------------------------------------------------------------------------
// TempDir

TempDir::TempDir(const std::string& prefix) {
  std::string templ = (fs::temp_directory_path() / (prefix + "-XXXXXX")).string();
  std::vector<char> buf(templ.begin(), templ.end());
  buf.push_back('\0');
  if (mkdtemp(buf.data()) == nullptr) throw std::runtime_error("mkdtemp " + templ + ": " + std::strerror(errno));
  path_ = buf.data();
}

TempDir::~TempDir() {
  const char* keep = std::getenv("PBD_ITEST_KEEP");
  if (keep != nullptr && std::string(keep) == "1") return;
  std::error_code ec;
  fs::remove_all(path_, ec);
}

// ---------------------------------------------------------------------------------------------------
// /proc helpers

static pid_t parent_of(pid_t pid) {
  const std::string stat = read_file("/proc/" + std::to_string(pid) + "/stat");
  const size_t rp = stat.rfind(')');   // the command may contain spaces and parentheses
  if (rp == std::string::npos) return -1;
  std::istringstream s(stat.substr(rp + 2));
  char state = 0;
  pid_t ppid = -1;
  s >> state >> ppid;
  return ppid;
}

std::vector<pid_t> descendants(pid_t root) {
  std::map<pid_t, pid_t> parent;
  if (DIR* d = opendir("/proc")) {
    while (dirent* e = readdir(d)) {
      char* end = nullptr;
      const long v = std::strtol(e->d_name, &end, 10);
      if (end == e->d_name || *end != '\0') continue;
      const pid_t p = static_cast<pid_t>(v);
      parent[p] = parent_of(p);
    }
    closedir(d);
  }
  std::vector<pid_t> out;
  std::set<pid_t> in{root};
  bool grew = true;
  while (grew) {   // fixed point: fine for the few hundred processes of a test machine
    grew = false;
    for (const auto& [p, pp] : parent) {
      if (in.count(pp) && !in.count(p)) {
        in.insert(p);
        out.push_back(p);
        grew = true;
      }
    }
  }
  return out;
}

std::string cmdline(pid_t pid) {
  std::string s = read_file("/proc/" + std::to_string(pid) + "/cmdline");
  for (char& c : s) {
    if (c == '\0') c = ' ';
  }
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

std::vector<pid_t> find_descendants(pid_t root, const std::vector<std::string>& needles) {
  std::vector<pid_t> out;
  for (pid_t p : descendants(root)) {
    const std::string c = cmdline(p);
    bool all = !c.empty();
    for (const auto& n : needles) all = all && c.find(n) != std::string::npos;
    if (all) out.push_back(p);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------------
// Child

Child::Child(const std::vector<std::string>& argv, const std::string& log_file,
             const std::map<std::string, std::string>& env)
    : log_(log_file) {
  if (argv.empty()) throw std::runtime_error("Child: empty argv");
  std::vector<std::string> envs;
  for (const auto& [k, v] : env) envs.push_back(k + "=" + v);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    setpgid(0, 0);
    // If the test process dies (crash, ctest timeout) the child is told to stop (the launcher then
    // stops its containers): nothing keeps running after the test.
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    const int fd = open(log_file.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      close(fd);
    }
    const int devnull = open("/dev/null", O_RDONLY);
    if (devnull >= 0) {
      dup2(devnull, 0);
      close(devnull);
    }
    for (const auto& e : envs) putenv(const_cast<char*>(e.c_str()));
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execvp(args[0], args.data());
    std::fprintf(stderr, "exec %s: %s\n", args[0], std::strerror(errno));
    _exit(127);
  }
  setpgid(pid, pid);   // also from the parent: no race with an early signal
  pid_ = pid;
}

Child::Child(Child&& o) noexcept : pid_(o.pid_), log_(std::move(o.log_)), exit_code_(o.exit_code_) { o.pid_ = -1; }

Child& Child::operator=(Child&& o) noexcept {
  if (this != &o) {
    stop();
    pid_ = o.pid_;
    log_ = std::move(o.log_);
    exit_code_ = o.exit_code_;
    o.pid_ = -1;
  }
  return *this;
}

Child::~Child() { stop(3000ms); }

void Child::reap(int status) {
  if (WIFEXITED(status)) exit_code_ = WEXITSTATUS(status);
  else if (WIFSIGNALED(status)) exit_code_ = 128 + WTERMSIG(status);
  else exit_code_ = -1;
}

bool Child::running() {
  if (pid_ <= 0 || exit_code_) return false;
  int status = 0;
  const pid_t r = waitpid(pid_, &status, WNOHANG);
  if (r == pid_) {
    reap(status);
    return false;
  }
  return r == 0;
}

std::optional<int> Child::wait_for(std::chrono::milliseconds timeout) {
  if (pid_ <= 0) return exit_code_;
  poll_until(timeout, [&] { return !running(); }, 20ms);
  return exit_code_;
}

void Child::signal(int sig) {
  if (pid_ > 0 && !exit_code_) kill(pid_, sig);
}

std::optional<int> Child::stop(std::chrono::milliseconds grace) {
  if (pid_ <= 0) return exit_code_;
  // Remember the whole tree first: once the child is gone its orphans are re-parented and lost to us.
  std::vector<pid_t> tree = descendants(pid_);
  if (running()) {
    kill(pid_, SIGINT);
    wait_for(grace);
  }
  if (running()) {
    tree = descendants(pid_);
    kill(pid_, SIGKILL);
    wait_for(2000ms);
  }
  for (pid_t p : descendants(pid_)) tree.push_back(p);
  for (pid_t p : tree) kill(p, SIGKILL);   // leftovers (pids of exited ones are not reused this fast)
  kill(-pid_, SIGKILL);                    // and the process group
  const auto code = exit_code_;
  pid_ = -1;
  return code;
}

int run(const std::vector<std::string>& argv, std::chrono::milliseconds timeout, const std::string& log) {
  const std::string out = log.empty() ? "/dev/null" : log;
  Child c(argv, out);
  const auto code = c.wait_for(timeout);
  if (!code) {
    c.stop(500ms);
    return -1;
  }
  c.stop();
  return *code;
}

void shm_clean() { run({"fastdds", "shm", "clean"}, 20000ms); }

// ---------------------------------------------------------------------------------------------------
// NetnsPair

static const char* kNsPrefix = "pbdit-";

std::string NetnsPair::unavailable_reason() {
  if (!is_root()) return "network-namespace tests need root (uid 0); run ctest as root to include them";
  if (run({"ip", "netns", "list"}, 5000ms) != 0) return "`ip netns list` failed: iproute2 missing or netns unsupported here";
  return "";
}

static std::vector<std::string> list_netns() {
  const std::string tmp = (fs::temp_directory_path() / ("pbdit-netns-" + std::to_string(getpid()) + ".txt")).string();
  run({"ip", "netns", "list"}, 5000ms, tmp);
  std::istringstream s(read_file(tmp));
  std::remove(tmp.c_str());
  std::vector<std::string> out;
  std::string line;
  while (std::getline(s, line)) {
    std::istringstream l(line);
    std::string name;
    l >> name;
    if (!name.empty()) out.push_back(name);
  }
  return out;
}

static void kill_in_netns(const std::string& ns) {
  const std::string tmp = (fs::temp_directory_path() / ("pbdit-pids-" + std::to_string(getpid()) + ".txt")).string();
  for (int round = 0; round < 3; ++round) {
    std::remove(tmp.c_str());
    run({"ip", "netns", "pids", ns}, 5000ms, tmp);
    std::istringstream s(read_file(tmp));
    bool any = false;
    pid_t p = 0;
    while (s >> p) {
      if (p > 1 && p != getpid()) {
        kill(p, SIGKILL);
        any = true;
      }
    }
    if (!any) break;
    std::this_thread::sleep_for(100ms);
  }
  std::remove(tmp.c_str());
}

static void delete_netns(const std::string& ns) {
  kill_in_netns(ns);
  run({"ip", "netns", "delete", ns}, 10000ms);
}

NetnsPair::NetnsPair(int subnet, bool multicast) {
  static std::atomic<int> counter{0};
  const int n = counter++;
  // Remove namespaces left by test runs that died (their pid is in the name and no longer alive).
  for (const auto& ns : list_netns()) {
    if (ns.rfind(kNsPrefix, 0) != 0) continue;
    const long owner = std::strtol(ns.c_str() + std::strlen(kNsPrefix), nullptr, 10);
    if (owner > 0 && owner != getpid() && kill(static_cast<pid_t>(owner), 0) != 0 && errno == ESRCH) delete_netns(ns);
  }
  const std::string tag = std::to_string(getpid()) + "-" + std::to_string(n);
  ns_a_ = kNsPrefix + tag + "-a";
  ns_b_ = kNsPrefix + tag + "-b";
  // Interface names are at most 15 characters.
  const std::string short_tag = std::to_string(getpid() % 1000000) + "x" + std::to_string(n % 100);
  veth_a_ = "pv" + short_tag + "a";
  veth_b_ = "pv" + short_tag + "b";
  const std::string net = "10.201." + std::to_string(subnet) + ".";
  addr_a_ = net + "1";
  addr_b_ = net + "2";

  const std::string mc = multicast ? "on" : "off";
  std::vector<std::vector<std::string>> steps = {
      {"ip", "netns", "add", ns_a_},
      {"ip", "netns", "add", ns_b_},
      {"ip", "-n", ns_a_, "link", "add", veth_a_, "type", "veth", "peer", "name", veth_b_, "netns", ns_b_},
      {"ip", "-n", ns_a_, "addr", "add", addr_a_ + "/24", "dev", veth_a_},
      {"ip", "-n", ns_b_, "addr", "add", addr_b_ + "/24", "dev", veth_b_},
      {"ip", "-n", ns_a_, "link", "set", "lo", "up"},
      {"ip", "-n", ns_b_, "link", "set", "lo", "up"},
      {"ip", "-n", ns_a_, "link", "set", veth_a_, "up", "multicast", mc},
      {"ip", "-n", ns_b_, "link", "set", veth_b_, "up", "multicast", mc},
  };
  if (multicast) {   // multicast (SPDP) leaves through the veth: the namespaces have no default route
    steps.push_back({"ip", "-n", ns_a_, "route", "add", "224.0.0.0/4", "dev", veth_a_});
    steps.push_back({"ip", "-n", ns_b_, "route", "add", "224.0.0.0/4", "dev", veth_b_});
  }
  for (const auto& step : steps) {
    if (run(step, 10000ms) != 0) {
      std::string cmd;
      for (const auto& a : step) cmd += a + " ";
      error_ = "netns setup step failed: " + cmd;
      teardown();
      return;
    }
  }
  // Wait (bounded) until each side can reach the other (when ping is installed).
  static const bool have_ping = run({"sh", "-c", "command -v ping"}, 2000ms) == 0;
  if (have_ping) {
    const bool reach = poll_until(5000ms, [&] {
      return run({"ip", "netns", "exec", ns_a_, "ping", "-c", "1", "-W", "1", addr_b_}, 3000ms) == 0;
    }, 100ms);
    if (!reach) {
      error_ = "veth link " + addr_a_ + " -> " + addr_b_ + " is not reachable";
      teardown();
      return;
    }
  }
  ok_ = true;
}

void NetnsPair::teardown() {
  if (!ns_a_.empty()) delete_netns(ns_a_);   // deleting a namespace deletes its end of the veth (and the pair)
  if (!ns_b_.empty()) delete_netns(ns_b_);
}

NetnsPair::~NetnsPair() { teardown(); }

std::vector<std::string> NetnsPair::exec_in(const std::string& ns, std::vector<std::string> argv) {
  std::vector<std::string> out = {"ip", "netns", "exec", ns};
  out.insert(out.end(), argv.begin(), argv.end());
  return out;
}

}  // namespace pbd::itest
