// pbd integration tests — harness: temporary folders, child processes with bounded waits, network
// namespaces joined by a veth pair, composition templates, polling with deadlines.
//
// Every wait in these tests has a bound; every resource (folder, process, namespace) is released by a
// destructor, so a failing assertion (which returns from the test body) still cleans up.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace pbd::itest {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

// ---------------------------------------------------------------------------------------------------
// Paths of the build (compile definitions set by tests/integration/CMakeLists.txt)

std::string pbd_cli();          ///< the `pbd` program of this build
std::string build_dir();        ///< the top-level build tree (holds pbddsConfig.cmake)
std::string source_dir();       ///< tests/integration/ in the source tree
std::string cmake_program();    ///< the cmake that configured this build

// ---------------------------------------------------------------------------------------------------
// Small utilities

std::string read_file(const std::string& path);            ///< "" if it cannot be read
void write_file(const std::string& path, const std::string& text);
bool file_exists(const std::string& path);
/// Replaces every @KEY@ in `text` by vars[KEY]; throws std::runtime_error naming a key left unreplaced.
std::string render(const std::string& text, const std::map<std::string, std::string>& vars);
/// Calls `done` every `interval` until it returns true or `timeout` has passed; returns its last result.
bool poll_until(std::chrono::milliseconds timeout, const std::function<bool()>& done,
                std::chrono::milliseconds interval = 50ms);
/// Runs a command to completion (bounded), output appended to `log` if given; returns the exit code,
/// 128+signal if killed by a signal, -1 if it could not start or timed out (then it is killed).
int run(const std::vector<std::string>& argv, std::chrono::milliseconds timeout, const std::string& log = "");
/// `fastdds shm clean` (removes shared-memory segments left by crashed processes; bounded).
void shm_clean();
bool is_root();

// ---------------------------------------------------------------------------------------------------
// DDS domain leases. Several test runs may share this host (other build trees, `ctest --repeat`, -j2):
// a fixed domain per test mixes their traffic (a second writer of the same content looks like
// duplicates to a sink). A lease holds a host-wide exclusive flock on /tmp/pbd-itest-domains/D.lock for
// one domain D of 180..219 (tests/README.md); successive leases rotate through the range (a counter file
// under the same lock directory), so a repetition never reuses the domain of the run just before it.

class DomainLease {
public:
  DomainLease();                      ///< throws std::runtime_error when every domain is leased
  ~DomainLease();
  DomainLease(const DomainLease&) = delete;
  DomainLease& operator=(const DomainLease&) = delete;
  int id() const { return domain_; }
  static constexpr int kFirst = 180, kLast = 219;

private:
  int domain_ = -1;
  int fd_ = -1;
};

/// A name unique on this host for this test run ("<pid>_<n>"): topics carry it, so that even a run on the
/// same domain could never feed another run's sinks.
std::string unique_tag();

// ---------------------------------------------------------------------------------------------------
// Temporary folder, removed at destruction (kept when PBD_ITEST_KEEP=1, for debugging)

class TempDir {
public:
  explicit TempDir(const std::string& prefix);
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }

private:
  std::string path_;
};

// ---------------------------------------------------------------------------------------------------
// A child process in its own process group, stdout+stderr to a log file. The destructor stops it and
// every process it started (SIGTERM, then SIGKILL after a grace period).

class Child {
public:
  Child() = default;
  /// Starts argv[0] (searched in PATH) with `env` added to the environment.
  Child(const std::vector<std::string>& argv, const std::string& log_file,
        const std::map<std::string, std::string>& env = {});
  ~Child();
  Child(Child&& o) noexcept;
  Child& operator=(Child&& o) noexcept;
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  pid_t pid() const { return pid_; }
  const std::string& log_file() const { return log_; }
  std::string log() const { return read_file(log_); }
  bool running();
  /// Waits at most `timeout` for the exit; returns the exit code (128+signal if killed), nullopt if still running.
  std::optional<int> wait_for(std::chrono::milliseconds timeout);
  void signal(int sig);               ///< to the child only
  /// SIGINT (graceful), wait up to `grace`, then SIGKILL to the child and all of its descendants.
  /// Returns the exit code seen (nullopt if it had to be killed).
  std::optional<int> stop(std::chrono::milliseconds grace = 5000ms);
  /// Exit code once it has exited.
  std::optional<int> exit_code() const { return exit_code_; }

private:
  void reap(int status);
  pid_t pid_ = -1;
  std::string log_;
  std::optional<int> exit_code_;
};

/// Every live descendant of `pid` (children, grandchildren, ...), from /proc.
std::vector<pid_t> descendants(pid_t pid);
/// The command line of a process (arguments joined by spaces), "" if gone.
std::string cmdline(pid_t pid);
/// Descendants of `root` whose command line contains every one of `needles`.
std::vector<pid_t> find_descendants(pid_t root, const std::vector<std::string>& needles);

// ---------------------------------------------------------------------------------------------------
// Two network namespaces joined by a veth pair: "machines" A (10.201.S.1/24) and B (10.201.S.2/24).
// Names are unique per test run (they carry the pid); the destructor kills what runs inside them and
// deletes them. Stale namespaces of dead test runs are removed by the constructor.

class NetnsPair {
public:
  /// Empty string if the namespace tests can run here, otherwise why not (for GTEST_SKIP).
  static std::string unavailable_reason();
  /// subnet: 1..254, the S in 10.201.S.x. multicast = false: the veth carries no multicast at all (no
  /// multicast flag, no multicast route), so only unicast discovery can work.
  explicit NetnsPair(int subnet, bool multicast = true);
  ~NetnsPair();
  NetnsPair(const NetnsPair&) = delete;
  NetnsPair& operator=(const NetnsPair&) = delete;

  const std::string& ns_a() const { return ns_a_; }
  const std::string& ns_b() const { return ns_b_; }
  const std::string& addr_a() const { return addr_a_; }
  const std::string& addr_b() const { return addr_b_; }
  /// `ip netns exec NS argv...`
  static std::vector<std::string> exec_in(const std::string& ns, std::vector<std::string> argv);
  bool ok() const { return ok_; }
  const std::string& error() const { return error_; }

private:
  void teardown();
  std::string ns_a_, ns_b_, veth_a_, veth_b_, addr_a_, addr_b_;
  bool ok_ = false;
  std::string error_;
};

}  // namespace pbd::itest
