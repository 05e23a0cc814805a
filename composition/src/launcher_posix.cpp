// pbd — the real launcher: fork/exec of containers (and of the discovery server), line-prefixed logs,
// SIGCHLD/SIGINT/SIGTERM through a self-pipe, driving the Supervisor state machine.
#include <pbd/composition_loader.hpp>
#include <pbd/launcher.hpp>
#include <pbd/msg/SystemPubSubTypes.h>
#include <pbd/raw.hpp>
#include <pbd/runtime.hpp>
#include <pbd/topic_traits.hpp>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <chrono>
#include <cstring>
#include <functional>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <sstream>

extern char** environ;

namespace pbd::launch {

std::vector<std::string> container_command(const std::string& exe, const std::string& file, const std::string& process) {
  return {exe, "container", file.empty() ? std::string("--embedded") : file, "--process", process};
}

namespace {

/// True when a TCP connection to host:port is accepted within 100 ms (then closed at once).
bool tcp_accepts(const std::string& host, int port) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  inet_pton(AF_INET, host.c_str(), &a.sin_addr);
  bool ok = false;
  if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) {
    ok = true;
  } else if (errno == EINPROGRESS) {
    pollfd p{fd, POLLOUT, 0};
    if (::poll(&p, 1, 100) == 1) {
      int err = 0;
      socklen_t len = sizeof err;
      ok = getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) == 0 && err == 0;
    }
  }
  close(fd);
  return ok;
}

int g_signal_pipe[2] = {-1, -1};
volatile sig_atomic_t g_stop_signal = 0;

void on_signal(int sig) {
  const int saved = errno;
  if (sig == SIGINT || sig == SIGTERM) g_stop_signal = sig;
  const char b = static_cast<char>(sig);
  if (g_signal_pipe[1] >= 0) {
    ssize_t n = write(g_signal_pipe[1], &b, 1);
    (void)n;
  }
  errno = saved;
}

class SteadyClock : public MonotonicClock {
public:
  double now_s() const override {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  }
};

/// Reads a child's output and writes it line by line with a "[name] " prefix.
struct OutputStream {
  int fd = -1;           // read end of the pipe
  bool is_err = false;   // child stderr → our stderr
  bool is_ready = false; // the readiness pipe of a pbd container (PBD_READY_FD)
  size_t index = 0;      // supervised process it belongs to
  std::string prefix;    // "[producer] "
  std::string partial;   // bytes after the last newline
};

/// What to exec for each supervised process.
struct Child {
  std::vector<std::string> argv;            // program and arguments
  std::vector<std::string> env;             // extra KEY=VALUE
  std::string name;                         // prefix
  std::string cwd;                          // working directory (empty: ours)
  bool ready_pipe = false;                  // give it PBD_READY_FD (a pbd container reports "configured")
};

/// The fd number a container finds its readiness pipe on.
constexpr int kReadyFd = 3;

class ForkSpawner : public Spawner {
public:
  ForkSpawner(std::vector<Child> children, std::ostream& out) : children_(std::move(children)), out_(out) {}

  std::vector<std::unique_ptr<OutputStream>> streams;   // open pipes of running children

  int spawn(size_t index, int restarts, std::string& error) override {
    const Child& c = children_[index];
    int out_pipe[2], err_pipe[2], ready_pipe[2] = {-1, -1};
    if (c.ready_pipe && pipe2(ready_pipe, O_CLOEXEC) != 0) {
      error = std::string("pipe: ") + std::strerror(errno);
      return -1;
    }
    if (pipe2(out_pipe, O_CLOEXEC) != 0) {
      error = std::string("pipe: ") + std::strerror(errno);
      return -1;
    }
    if (pipe2(err_pipe, O_CLOEXEC) != 0) {
      error = std::string("pipe: ") + std::strerror(errno);
      close(out_pipe[0]);
      close(out_pipe[1]);
      return -1;
    }
    // Everything the child needs is built before fork (only async-signal-safe calls after it).
    std::vector<char*> argv;
    for (const auto& a : c.argv) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    std::vector<std::string> env_store;
    for (char** e = environ; *e; ++e) {
      const std::string kv = *e;
      bool overridden = false;
      for (const auto& x : c.env) {
        if (kv.compare(0, x.find('=') + 1, x, 0, x.find('=') + 1) == 0) overridden = true;
      }
      if (kv.rfind("PBD_RESTARTS=", 0) == 0 || kv.rfind("PBD_READY_FD=", 0) == 0) overridden = true;
      if (!overridden) env_store.push_back(kv);
    }
    for (const auto& x : c.env) env_store.push_back(x);
    env_store.push_back("PBD_RESTARTS=" + std::to_string(restarts));
    if (c.ready_pipe) env_store.push_back("PBD_READY_FD=" + std::to_string(kReadyFd));
    const char* cwd = c.cwd.empty() ? nullptr : c.cwd.c_str();
    std::vector<char*> envp;
    for (const auto& e : env_store) envp.push_back(const_cast<char*>(e.c_str()));
    envp.push_back(nullptr);
    const bool search_path = c.argv[0].find('/') == std::string::npos;
    std::vector<std::string> path_candidates;
    if (search_path) {
      const char* path = std::getenv("PATH");
      std::stringstream ss(path ? path : "/usr/bin:/bin");
      std::string dir;
      while (std::getline(ss, dir, ':')) path_candidates.push_back((dir.empty() ? "." : dir) + "/" + c.argv[0]);
    }

    const pid_t parent = getpid();
    const pid_t pid = fork();
    if (pid < 0) {
      error = std::string("fork: ") + std::strerror(errno);
      close(out_pipe[0]); close(out_pipe[1]); close(err_pipe[0]); close(err_pipe[1]);
      if (ready_pipe[0] >= 0) { close(ready_pipe[0]); close(ready_pipe[1]); }
      return -1;
    }
    if (pid == 0) {
      setpgid(0, 0);                      // own process group: terminal Ctrl-C reaches only the launcher
      prctl(PR_SET_PDEATHSIG, SIGTERM);   // a killed launcher takes its children with it
      if (getppid() != parent) _exit(126);
      signal(SIGINT, SIG_DFL);
      signal(SIGTERM, SIG_DFL);
      signal(SIGCHLD, SIG_DFL);
      sigset_t none;
      sigemptyset(&none);
      sigprocmask(SIG_SETMASK, &none, nullptr);
      dup2(out_pipe[1], 1);
      dup2(err_pipe[1], 2);
      if (ready_pipe[1] >= 0) {
        if (ready_pipe[1] == kReadyFd) fcntl(kReadyFd, F_SETFD, 0);   // dup2 onto itself keeps CLOEXEC
        else dup2(ready_pipe[1], kReadyFd);
      }
      if (cwd && chdir(cwd) != 0) {
        const char* msg = "cannot change to the working directory ";
        ssize_t n = write(2, msg, std::strlen(msg));
        n = write(2, cwd, std::strlen(cwd));
        n = write(2, "\n", 1);
        (void)n;
        _exit(127);
      }
      if (search_path) {
        for (const auto& cand : path_candidates) execve(cand.c_str(), argv.data(), envp.data());
      } else {
        execve(argv[0], argv.data(), envp.data());
      }
      const char* msg = "exec failed: ";
      ssize_t n = write(2, msg, std::strlen(msg));
      n = write(2, argv[0], std::strlen(argv[0]));
      n = write(2, "\n", 1);
      (void)n;
      _exit(127);
    }
    setpgid(pid, pid);
    close(out_pipe[1]);
    close(err_pipe[1]);
    if (ready_pipe[1] >= 0) close(ready_pipe[1]);
    for (int k = 0; k < 3; ++k) {
      if (k == 2 && ready_pipe[0] < 0) break;
      auto s = std::make_unique<OutputStream>();
      s->fd = k == 0 ? out_pipe[0] : k == 1 ? err_pipe[0] : ready_pipe[0];
      fcntl(s->fd, F_SETFL, fcntl(s->fd, F_GETFL) | O_NONBLOCK);
      s->is_err = k == 1;
      s->is_ready = k == 2;
      s->index = index;
      s->prefix = "[" + c.name + "] ";
      streams.push_back(std::move(s));
    }
    return pid;
  }

  void signal(int pid, bool kill_it) override {
    if (pid <= 0) return;
    const int sig = kill_it ? SIGKILL : SIGTERM;
    if (::kill(-pid, sig) != 0) ::kill(pid, sig);   // the group; the process alone if it has left it
  }

  /// Reads what is available on stream `s`; returns false at EOF (stream closed). A readiness pipe
  /// that delivers its line calls `on_ready(index)`.
  bool drain(OutputStream& s, const std::function<void(size_t)>& on_ready = {}) {
    char buf[4096];
    for (;;) {
      const ssize_t n = read(s.fd, buf, sizeof buf);
      if (n > 0 && s.is_ready) {
        if (on_ready) on_ready(s.index);
        continue;
      }
      if (n > 0) {
        s.partial.append(buf, static_cast<size_t>(n));
        size_t nl;
        while ((nl = s.partial.find('\n')) != std::string::npos) {
          emit(s, s.partial.substr(0, nl));
          s.partial.erase(0, nl + 1);
        }
        continue;
      }
      if (n == 0) {
        if (!s.partial.empty() && !s.is_ready) emit(s, s.partial);
        s.partial.clear();
        return false;
      }
      if (errno == EINTR) continue;
      return errno == EAGAIN || errno == EWOULDBLOCK;
    }
  }

private:
  void emit(const OutputStream& s, const std::string& line) {
    std::ostream& o = s.is_err ? std::cerr : out_;
    o << s.prefix << line << "\n";
    o.flush();
  }
  std::vector<Child> children_;
  std::ostream& out_;
};

namespace dds = eprosima::fastdds::dds;

/// The link between the launchers of one composition's machines (topic `system/launch`, pbd::msg::LaunchEnd,
/// reliable volatile): the launcher of an `ends_launch` process's machine publishes that the process ended
/// the launch; the launchers of the other machines take it and stop theirs. Volatile on purpose: a launch
/// started later never sees the end of an earlier one. Made only when the composition needs it (launched
/// with --machine, an `ends_launch` process somewhere, processes on more than one machine).
class LaunchLink : public dds::DataReaderListener {
public:
  /// `publish`: an `ends_launch` process runs here (a writer); `listen`: one runs on another machine (a reader).
  LaunchLink(const Composition& c, const std::string& machine, bool publish, bool listen, int wake_fd)
      : composition_(c.name), machine_(machine), wake_fd_(wake_fd) {
    Composition me = c;
    me.security.identity = "launcher." + machine;   // DDS-Security: this machine's launcher (security.hpp)
    participant_ = create_participant(me, machine, "pbd-launch");
    dds::TypeSupport type(new pbd::msg::LaunchEndPubSubType());
    type.register_type(participant_);
    topic_ = participant_->create_topic("system/launch", type.get_type_name(), dds::TOPIC_QOS_DEFAULT);
    publisher_ = participant_->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
    subscriber_ = participant_->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
    dds::DataWriterQos wq = dds::DATAWRITER_QOS_DEFAULT;
    wq.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
    wq.durability().kind = dds::VOLATILE_DURABILITY_QOS;
    wq.history().kind = dds::KEEP_LAST_HISTORY_QOS;
    wq.history().depth = 4;
    dds::DataReaderQos rq = dds::DATAREADER_QOS_DEFAULT;
    rq.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
    rq.durability().kind = dds::VOLATILE_DURABILITY_QOS;
    rq.history().kind = dds::KEEP_LAST_HISTORY_QOS;
    rq.history().depth = 4;
    if (topic_ && publisher_ && subscriber_) {
      if (publish) writer_ = publisher_->create_datawriter(topic_, wq);
      if (listen) reader_ = subscriber_->create_datareader(topic_, rq, this, dds::StatusMask::data_available());
    }
    if ((publish && !writer_) || (listen && !reader_)) {
      close();
      throw ConfigError("Fast DDS refused the launcher's `system/launch` endpoints on domain " +
                        std::to_string(c.dds.domain) + " (Fast DDS logs the details)");
    }
  }
  ~LaunchLink() override { close(); }

  /// Tells the other machines' launchers that `end` ended the launch (returns at once).
  void publish(const LaunchEnd& end) {
    pbd::msg::LaunchEnd m;
    m.schema_version(pbd::TopicTraits<pbd::msg::LaunchEnd>::schema_version);
    m.composition(composition_);
    m.machine(machine_);
    m.process(end.process);
    m.exit_code(end.code);
    m.how(end.how);
    char host[256] = {};
    gethostname(host, sizeof host - 1);
    m.host(host);
    m.stamp_ns(std::chrono::duration_cast<std::chrono::nanoseconds>(
                   std::chrono::system_clock::now().time_since_epoch()).count());
    if (!writer_) return;
    writer_->write(&m);
    published_ = true;
  }
  /// Before the launcher exits: waits (bounded) until the matched launchers have acknowledged the end.
  void flush(std::chrono::milliseconds timeout) {
    if (published_ && writer_) writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(timeout.count() * 1e-3));
  }
  /// The end of this composition's launch published by another machine's launcher, if one arrived.
  std::optional<LaunchEnd> take() {
    pbd::msg::LaunchEnd m;
    dds::SampleInfo info;
    while (reader_ && reader_->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || m.composition() != composition_ || m.machine() == machine_) continue;
      LaunchEnd e;
      e.process = m.process();
      e.machine = m.machine();
      e.code = m.exit_code();
      e.how = m.how();
      return e;
    }
    return std::nullopt;
  }
  /// Launchers of other machines listening now (this launcher's own reader, if it has one, not counted).
  int matched_launchers() const {
    dds::PublicationMatchedStatus st;
    if (!writer_ || writer_->get_publication_matched_status(st) != ReturnCode_t::RETCODE_OK) return 0;
    return std::max(0, st.current_count - (reader_ ? 1 : 0));
  }

private:
  using ReturnCode_t = eprosima::fastrtps::types::ReturnCode_t;
  void on_data_available(dds::DataReader*) override {
    const char b = 'L';   // wakes the launcher's poll loop (the self-pipe of the signals)
    if (wake_fd_ >= 0) {
      ssize_t n = write(wake_fd_, &b, 1);
      (void)n;
    }
  }
  void close() {
    if (!participant_) return;
    if (reader_) reader_->set_listener(nullptr);
    participant_->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
    participant_ = nullptr;
    writer_ = nullptr;
    reader_ = nullptr;
  }
  std::string composition_, machine_;
  int wake_fd_ = -1;
  dds::DomainParticipant* participant_ = nullptr;
  dds::Topic* topic_ = nullptr;
  dds::Publisher* publisher_ = nullptr;
  dds::Subscriber* subscriber_ = nullptr;
  dds::DataWriter* writer_ = nullptr;
  dds::DataReader* reader_ = nullptr;
  bool published_ = false;
};

}  // namespace

int run_launch(const Composition& c, const LaunchOptions& o, std::ostream& out) {
  // The program itself, by its real path (so that `ps` shows `.../pbd container FILE --process NAME`).
  std::string exe = o.self_exe;
  if (exe.empty()) {
    char buf[4096];
    const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
    exe = n > 0 ? std::string(buf, static_cast<size_t>(n)) : std::string("/proc/self/exe");
  }
  if (!o.machine.empty() && !c.machine(o.machine)) {
    std::string names;
    for (const auto& m : c.machines) names += (names.empty() ? "" : ", ") + m.name;
    throw ConfigError("unknown machine `" + o.machine + "`; machines of " + c.file + ": " + names);
  }
  std::vector<SupervisedProcess> procs;
  std::vector<Child> children;
  // The discovery server first (stopped last), when it runs on this machine.
  if (c.dds.discovery == DiscoveryMode::Server && (o.machine.empty() || o.machine == c.dds.server_machine)) {
    const MachineSpec* m = c.machine(c.dds.server_machine);
    SupervisedProcess sp;
    sp.name = "discovery-server";
    sp.restart.when = RestartPolicy::When::Always;
    sp.auxiliary = true;
    procs.push_back(sp);
    children.push_back({{o.fastdds, "discovery", "-i", "0", "-l", m ? m->address : "127.0.0.1", "-p",
                         std::to_string(c.dds.server_port)},
                        {},
                        sp.name,
                        "",
                        false});
  }
  const auto mine = start_order(c, processes_on(c, o.machine));
  if (mine.empty()) {
    out << "pbd launch: no process of " << c.file << " runs on machine `" << o.machine << "`\n";
    return 0;
  }
  const size_t first = procs.size();   // index of the first composition process
  std::map<std::string, size_t> index_of;
  for (size_t k = 0; k < mine.size(); ++k) index_of[mine[k]->name] = first + k;
  // Readiness checks the launcher makes for command processes (TCP port, topic writer).
  struct ReadyCheck {
    size_t index;
    ReadySpec spec;
  };
  std::vector<ReadyCheck> checks;
  // Readiness matters (and its timeout applies) only for processes that others here depend on.
  std::set<std::string> awaited;
  for (const ProcessSpec* p : mine) {
    for (const auto& d : p->depends_on) awaited.insert(d);
  }
  for (const ProcessSpec* p : mine) {
    SupervisedProcess sp;
    sp.name = p->name;
    sp.restart = p->restart;
    for (const auto& d : p->depends_on) {
      auto it = index_of.find(d);
      if (it != index_of.end()) sp.depends_on.push_back(it->second);
    }
    sp.ready_timeout_s = p->ready.timeout_s;
    sp.ends_launch = p->ends_launch;
    std::vector<std::string> env{"PBD_MACHINE=" + p->machine, "PBD_PROCESS=" + p->name};
    if (p->is_command()) {
      for (const auto& [k, v] : p->env) env.push_back(k + "=" + v);
      sp.wait_ready = awaited.count(p->name) && (p->ready.tcp_port > 0 || !p->ready.topic.empty());
      if (sp.wait_ready) checks.push_back({procs.size(), p->ready});
      children.push_back({p->command, env, p->name, p->cwd, false});
    } else {
      sp.wait_ready = awaited.count(p->name) > 0;   // its container reports when its components are configured
      children.push_back({container_command(exe, c.embedded ? std::string() : c.file, p->name), env, p->name, "", true});
    }
    procs.push_back(sp);
  }
  // Topic readiness needs a participant on the composition's domain: made only when asked for.
  std::unique_ptr<raw::Domain> domain;
  for (const auto& ch : checks) {
    if (!ch.spec.topic.empty() && !domain) {
      domain = std::make_unique<raw::Domain>(c, o.machine.empty() ? c.processes.front().machine : o.machine,
                                             "pbd-launch");
    }
  }
  for (const auto& w : c.warnings) out << w << "\n";

  // Signals arrive through a self-pipe, so the poll loop sees them.
  if (pipe2(g_signal_pipe, O_CLOEXEC | O_NONBLOCK) != 0) {
    throw ConfigError(std::string("pipe: ") + std::strerror(errno));
  }
  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  struct sigaction old_int{}, old_term{}, old_chld{};
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);
  sigaction(SIGCHLD, &sa, &old_chld);
  g_stop_signal = 0;

  // `ends_launch` across machines: this launcher tells the others when its `ends_launch` process ended, and
  // listens for the end of one on another machine. Needed only with --machine and several machines.
  std::unique_ptr<LaunchLink> link;
  if (!o.machine.empty()) {
    bool other_machines = false, ends_here = false, ends_elsewhere = false;
    for (const auto& p : c.processes) {
      const bool here = p.machine == o.machine;
      other_machines = other_machines || !here;
      if (p.ends_launch) (here ? ends_here : ends_elsewhere) = true;
    }
    if (other_machines && (ends_here || ends_elsewhere)) {
      try {
        link = std::make_unique<LaunchLink>(c, o.machine, ends_here, ends_elsewhere, g_signal_pipe[1]);
      } catch (...) {
        sigaction(SIGINT, &old_int, nullptr);
        sigaction(SIGTERM, &old_term, nullptr);
        sigaction(SIGCHLD, &old_chld, nullptr);
        close(g_signal_pipe[0]);
        close(g_signal_pipe[1]);
        g_signal_pipe[0] = g_signal_pipe[1] = -1;
        throw;
      }
    }
  }

  SteadyClock clock;
  ForkSpawner spawner(children, out);
  Supervisor sup(procs, spawner, clock, o.stop_timeout_s);
  sup.on_event = [&](const std::string& s) { out << "pbd launch: " << s << "\n" << std::flush; };
  sup.on_launch_end = [&](const LaunchEnd& end) {
    if (!link) return;
    link->publish(end);
    out << "pbd launch: told " << link->matched_launchers() << " launcher(s) of other machines on `system/launch`\n"
        << std::flush;
  };
  bool table_printed = false;
  sup.on_started = [&](size_t i, int pid) {
    if (table_printed) out << "pbd launch: started `" << procs[i].name << "` (pid " << pid << ")\n" << std::flush;
  };

  out << "pbd launch: composition `" << c.name << "` (" << c.file << "), domain " << c.dds.domain << ", discovery "
      << to_string(c.dds.discovery) << (o.machine.empty() ? std::string(", all machines") : ", machine " + o.machine)
      << "\n";
  {
    std::string order;
    for (size_t k = 0; k < procs.size(); ++k) {
      order += (k ? " -> " : "") + procs[k].name;
      if (!procs[k].depends_on.empty()) {
        std::string deps;
        for (size_t d : procs[k].depends_on) deps += (deps.empty() ? "" : ", ") + procs[d].name;
        order += " (after " + deps + ")";
      }
    }
    out << "pbd launch: start order: " << order << "\n";
  }
  sup.start();
  // Where each component runs.
  out << std::left << std::setw(14) << "MACHINE" << std::setw(18) << "PROCESS" << std::setw(9) << "PID"
      << "COMPONENT (TYPE)\n";
  for (size_t i = 0; i < procs.size(); ++i) {
    const ProcessStatus& st = sup.status()[i];
    const ProcessSpec* p = c.process(procs[i].name);
    const std::string machine = p ? p->machine : c.dds.server_machine;
    std::string comps;
    if (p && p->is_command()) {
      for (const auto& a : p->command) comps += (comps.empty() ? "command: " : " ") + a;
    } else if (p) {
      for (const auto& ci : p->components) comps += (comps.empty() ? "" : ", ") + ci.name + " (" + ci.type + ")";
    } else {
      comps = "fastdds discovery server on port " + std::to_string(c.dds.server_port);
    }
    out << std::setw(14) << machine << std::setw(18) << procs[i].name << std::setw(9)
        << (st.state == ProcState::Running ? std::to_string(st.pid) : std::string(to_string(st.state))) << comps
        << "\n";
  }
  out << std::flush;
  table_printed = true;

  const double t0 = clock.now_s();
  bool duration_done = false;
  double next_check_s = 0;
  auto run_checks = [&] {
    if (clock.now_s() < next_check_s) return;
    next_check_s = clock.now_s() + 0.1;
    for (const auto& ch : checks) {
      const ProcessStatus& st = sup.status()[ch.index];
      if (st.state != ProcState::Running || st.ready) continue;
      bool ok = false;
      if (ch.spec.tcp_port > 0) ok = tcp_accepts(ch.spec.tcp_host, ch.spec.tcp_port);
      if (!ch.spec.topic.empty() && domain) ok = domain->wait_writer(ch.spec.topic, std::chrono::nanoseconds(0)).has_value();
      if (ok) sup.on_ready(ch.index);
    }
  };
  while (!sup.finished()) {
    run_checks();
    double wait = sup.poll();
    for (const auto& ch : checks) {
      const ProcessStatus& st = sup.status()[ch.index];
      if (st.state == ProcState::Running && !st.ready && (wait < 0 || wait > 0.1)) wait = 0.1;
    }
    if (o.duration_s > 0 && !duration_done) {
      const double left = t0 + o.duration_s - clock.now_s();
      if (left <= 0) {
        duration_done = true;
        char d[32];
        std::snprintf(d, sizeof d, "%g", o.duration_s);
        sup.shutdown(std::string("duration of ") + d + " s elapsed");
        continue;
      }
      if (wait < 0 || left < wait) wait = left;
    }
    std::vector<pollfd> fds;
    fds.push_back({g_signal_pipe[0], POLLIN, 0});
    for (const auto& s : spawner.streams) fds.push_back({s->fd, POLLIN, 0});
    const int timeout_ms = wait < 0 ? 1000 : static_cast<int>(wait * 1000.0) + 1;
    const int r = ::poll(fds.data(), fds.size(), timeout_ms);
    if (r < 0 && errno != EINTR) break;
    if (fds[0].revents & POLLIN) {
      char b[64];
      while (read(g_signal_pipe[0], b, sizeof b) > 0) {
      }
    }
    // Output first, so a child's last lines come before the news of its exit.
    for (size_t k = 1; k < fds.size(); ++k) {
      if (fds[k].revents & (POLLIN | POLLHUP | POLLERR)) {
        OutputStream& s = *spawner.streams[k - 1];
        if (!spawner.drain(s, [&](size_t i) { sup.on_ready(i); })) {
          close(s.fd);
          s.fd = -1;
        }
      }
    }
    spawner.streams.erase(std::remove_if(spawner.streams.begin(), spawner.streams.end(),
                                         [](const std::unique_ptr<OutputStream>& s) { return s->fd < 0; }),
                          spawner.streams.end());
    int status = 0;
    pid_t pid;
    while ((pid = waitpid(-1, &status, WNOHANG)) > 0) {
      ExitStatus st;
      if (WIFSIGNALED(status)) {
        st.signaled = true;
        st.code = WTERMSIG(status);
      } else {
        st.code = WEXITSTATUS(status);
      }
      sup.on_exit(pid, st);
    }
    if (link && !sup.shutting_down()) {
      if (auto end = link->take()) sup.end_launch(*end);
    }
    if (g_stop_signal != 0 && !sup.shutting_down()) {
      sup.shutdown(std::string("received ") + (g_stop_signal == SIGINT ? "SIGINT" : "SIGTERM"));
    }
  }
  if (link) link->flush(std::chrono::milliseconds(3000));   // the other launchers have heard of the end
  link.reset();
  // Remaining output of the children.
  for (auto& s : spawner.streams) {
    spawner.drain(*s);   // non-blocking: a grandchild left holding the pipe cannot stall the exit
    close(s->fd);
  }
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  sigaction(SIGCHLD, &old_chld, nullptr);
  close(g_signal_pipe[0]);
  close(g_signal_pipe[1]);
  g_signal_pipe[0] = g_signal_pipe[1] = -1;

  for (const auto& s : sup.status()) {
    if (s.state == ProcState::Failed) {
      out << "pbd launch: FAILED `" << s.name << "`: " << s.failure << "\n";
    }
  }
  std::string ended;
  if (const auto& e = sup.ended_by()) {
    ended = " (ended by `" + e->process + "`" + (e->machine.empty() ? std::string() : " on machine `" + e->machine + "`") +
            ": " + e->how + ")";
  }
  out << "pbd launch: " << (sup.failed() ? "finished with failures" : "finished") << ended << ", exit code "
      << sup.exit_code() << "\n" << std::flush;
  return sup.exit_code();
}

}  // namespace pbd::launch
