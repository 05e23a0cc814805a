// pbd — the composition model: which components run in which process on which machine, with which
// parameters, remaps and QoS. Loaded from YAML (config/compositions/*.yaml) and validated as a whole
// before anything starts; every error names file, line and key.
#pragma once

#include <pbd/component.hpp>

#include <map>
#include <string>
#include <vector>

namespace pbd {

/// Where something was written: for error messages "FILE:LINE: key `K`".
struct SourceRef {
  std::string file;   ///< path as given (or "<embedded:NAME>")
  int line = 0;       ///< 1-based
  int column = 0;     ///< 1-based
  std::string key;    ///< dotted path: processes[1].components[0].params.rate_hz
  std::string str() const;   ///< "FILE:LINE:COL: key `KEY`"
};

enum class DiscoveryMode {
  Multicast,      ///< SPDP over multicast (default)
  Unicast,        ///< no multicast: initial peers are the machines' addresses
  Server          ///< a Fast DDS discovery server, started by the launcher on `server_machine`
};

/// Participant transport settings (`dds.transport`), for large samples (depth frames): 0 keeps Fast DDS's
/// default. Any of them set replaces the built-in transports by shared memory + UDPv4 with these sizes
/// (UDPv4 alone with `shared_memory: false`). Which are needed when: composition/README.md, "Large samples".
struct TransportSpec {
  bool shared_memory = true;            ///< false: UDPv4 only, also between processes of one host
  int64_t shm_segment_bytes = 0;        ///< shared-memory segment per participant (Fast DDS default 512 KiB) [bytes]
  int64_t socket_buffer_bytes = 0;      ///< UDP send and receive socket buffers (capped by net.core.[rw]mem_max) [bytes]
  bool async_publishing = false;        ///< every writer publishes asynchronously through the flow controller
  int64_t flow_bytes_per_period = 0;    ///< async: at most this many bytes per period (0: unlimited) [bytes]
  int64_t flow_period_ms = 100;         ///< async: the flow controller's period [ms]
  bool custom() const { return !shared_memory || shm_segment_bytes > 0 || socket_buffer_bytes > 0; }
};

struct DdsSpec {
  int domain = 0;                       ///< DDS domain id, 0..232
  DiscoveryMode discovery = DiscoveryMode::Multicast;
  std::string server_machine;           ///< Server mode: machine that runs the discovery server
  int server_port = 11811;              ///< Server mode: UDP port of the server
  std::string qos_file;                 ///< Fast DDS XML profiles file (resolved path), may be empty
  double lease_announcement_s = 0.5;    ///< participant announcement period (fast discovery)
  TransportSpec transport;              ///< shared-memory segment, socket buffers, asynchronous publishing
  SourceRef where;                      ///< where `dds:` was written
};

struct MachineSpec {
  std::string name;                     ///< key in `machines:`
  std::string address;                  ///< IPv4 address the machine's processes use
  SourceRef where;                      ///< where the machine was declared
};

struct RestartPolicy {
  enum class When { Never, OnFailure, Always };
  When when = When::OnFailure;          ///< never; on a non-zero exit or a signal; after any exit
  int max_restarts = 5;                 ///< within `window_s`; then the process is given up (failure)
  double window_s = 60.0;               ///< sliding window in which restarts are counted [s]
  double backoff_initial_s = 0.2;       ///< first restart delay, doubled each time up to backoff_max_s
  double backoff_max_s = 5.0;           ///< upper bound of the restart delay [s]
};
const char* to_string(RestartPolicy::When w);   ///< "never", "on-failure", "always"
const char* to_string(DiscoveryMode m);         ///< "multicast", "unicast", "server"

struct ComponentInstance {
  std::string type;                     ///< registered component type
  std::string name;                     ///< unique in the composition (default: the type)
  std::map<std::string, ParamValue> params;         ///< every declared parameter, defaults filled in
  std::map<std::string, std::string> remaps;        ///< port name or logical topic → topic
  std::map<std::string, std::string> qos_profiles;  ///< port name → profile name in the QoS XML file
  SourceRef where;                                  ///< where the instance was declared
  std::map<std::string, SourceRef> param_where;     ///< where each explicitly given parameter was written

  /// The topic a port of this instance uses after remapping (port name first, then the logical topic).
  std::string topic_of(const PortInfo& port) const;
};

/// What a process does when one of its components enters the error state (`on_component_error:`).
enum class ErrorPolicy {
  Recover,   ///< cleanup → configure → activate in place, with backoff; neighbours keep running (default)
  Exit,      ///< the process exits non-zero at once; the launcher's restart policy applies
  Stay       ///< the component stays in error; the process keeps running (and exits non-zero at the end)
};
const char* to_string(ErrorPolicy p);   ///< "recover", "exit", "stay"

/// How a component is recovered (`recovery:`); more than max_attempts within window_s: the process exits.
struct RecoveryPolicy {
  int max_attempts = 5;                 ///< recoveries of one component within window_s before giving up
  double window_s = 60.0;               ///< sliding window in which recoveries are counted [s]
  double backoff_initial_s = 0.2;       ///< first recovery delay, doubled each time up to backoff_max_s [s]
  double backoff_max_s = 5.0;           ///< upper bound of the recovery delay [s]
};

/// The process's clock (`clock:`): see ClockKind in component.hpp.
struct ClockSpec {
  ClockKind kind = ClockKind::System;   ///< System or Topic (Manual is for tests, not compositions)
  std::string topic = "system/clock";   ///< Topic: where the time is published (pbd::msg::ClockTick)
  double lost_after_s = 2.0;            ///< Topic: wall time without a tick after which status says "clock lost" [s]
};

/// Real-time settings of a process (`realtime:`): refused at start when not permitted, never ignored.
struct RealtimeSpec {
  int priority = 0;                     ///< SCHED_FIFO priority of the process's loop threads, 1..99; 0: none
  std::vector<int> cpus;                ///< CPU affinity of the whole process (empty: any CPU)
};

/// When a process counts as ready for the processes that depend on it (`ready:`). A pbd process is ready
/// when its components are configured; a command process when the given TCP port accepts a connection
/// or the given topic has a writer, or as soon as it is started when neither is given.
struct ReadySpec {
  std::string tcp_host;                 ///< `tcp: HOST:PORT` (or `tcp: PORT`: 127.0.0.1); empty: none
  int tcp_port = 0;                     ///< 1..65535
  std::string topic;                    ///< `topic: NAME`: ready when a writer of it is discovered; empty: none
  double timeout_s = 30.0;              ///< not ready within this long after a start: the launch fails [s]
};

struct ProcessSpec {
  std::string name;                     ///< unique in the composition
  std::string machine;                  ///< a key of Composition::machines
  RestartPolicy restart;                ///< what the launcher does when the process exits
  ErrorPolicy on_component_error = ErrorPolicy::Recover;   ///< what the host does with a component in error
  RecoveryPolicy recovery;              ///< backoff and bound of in-place recoveries
  ClockSpec clock;                      ///< system or topic clock
  RealtimeSpec realtime;                ///< SCHED_FIFO priority and CPU affinity
  std::vector<ComponentInstance> components;   ///< hosted on one DomainParticipant, in start order
  /// An external program instead of components (`command: [argv...]`): a simulator, another vendor's DDS
  /// program, a driver. argv[0] is looked up in PATH unless it contains a '/'.
  std::vector<std::string> command;
  std::map<std::string, std::string> env;   ///< extra environment of a command process
  std::string cwd;                      ///< working directory of a command process (resolved; empty: inherited)
  std::vector<std::string> depends_on;  ///< processes (same machine) that must be ready before this one starts
  ReadySpec ready;                      ///< when this process is ready for its dependents
  /// `ends_launch: true`: when this process ends for good (exits and is not restarted), the launcher stops
  /// every other process in reverse start order and `pbd launch` exits with this process's exit code. The
  /// launchers of the other machines end too (topic `system/launch`, see launcher.hpp).
  bool ends_launch = false;
  SourceRef where;                      ///< where the process was declared
  bool is_command() const { return !command.empty(); }
};

/// How a topic is protected by DDS-Security (`security.protect`): access control plus signing or encryption.
enum class Protection {
  None,      ///< no access control, no crypto: any authenticated participant may read and write
  Sign,      ///< access control; samples and their discovery data signed (AES-GMAC), readable on the wire
  Encrypt    ///< access control; samples and their discovery data encrypted (AES-GCM)
};
const char* to_string(Protection p);   ///< "none", "sign", "encrypt"

/// One `security.protect` entry: topics matching `pattern` (fnmatch: `*`, `?`, `[...]`) get `protection`.
/// The first matching entry decides; a topic no entry matches gets SecuritySpec::default_protection.
struct TopicProtection {
  std::string pattern;                  ///< effective topic name or pattern: "robot/*"
  Protection protection = Protection::Encrypt;
  SourceRef where;
};

/// Topics an identity may write and read beyond its components' declared ports (`security.grants` for a
/// process, `security.identities` for a tool): effective topic names or patterns. A pattern never grants a
/// command topic (SecuritySpec::command_topics) for writing; only the topic's exact name does.
struct TopicGrant {
  std::vector<std::string> writes;
  std::vector<std::string> reads;
  SourceRef where;
};

/// An identity that is not a process (`security.identities`): an operator's CLI tools, a recorder
/// started by hand. Its private key is made on `machine`.
struct ExtraIdentity {
  std::string name;                     ///< [A-Za-z0-9_.-]+, unique among identities
  std::string machine;                  ///< a key of `machines:`
  TopicGrant grant;                     ///< what it may write and read
  SourceRef where;
};

/// `security:` (off by default): DDS-Security (PKI-DH authentication, signed governance and permissions,
/// AES-GCM-GMAC crypto) for every participant of the composition. docs/security.md has the whole story.
struct SecuritySpec {
  bool enabled = false;                 ///< `security:` given and `enabled` not false
  std::string keystore;                 ///< the keystore folder (resolved against the file's folder)
  std::vector<TopicProtection> protect; ///< per topic or pattern, first match wins
  Protection default_protection = Protection::Sign;   ///< topics no `protect` entry matches
  /// Topics a pattern never grants for writing (a player or relay with `writes: ["*"]` cannot command the
  /// arm); default: the player's command topics (robot/cmd_*, robot/control, executor/control, sim/hand,
  /// perturbation/events, also under a namespace).
  std::vector<std::string> command_topics{"robot/cmd_*", "robot/control", "executor/control", "sim/hand",
                                          "perturbation/events"};
  std::map<std::string, TopicGrant> grants;     ///< process name → topics beyond its components' ports
  std::vector<ExtraIdentity> identities;        ///< identities of tools and hand-started programs
  int validity_days = 365;              ///< certificates and permissions signed by `pbd keys sign` [days]
  SourceRef where;                      ///< where `security:` was written
  /// Who this program is (not from YAML): the process host sets its process name, the launcher
  /// "launcher.MACHINE", a CLI tool its --identity (or $PBD_IDENTITY). Empty: no identity.
  std::string identity;
};

struct Composition {
  std::string name;                     ///< `name:` (default: the file's stem)
  std::string file;                     ///< the file it was loaded from
  DdsSpec dds;                          ///< domain, discovery, QoS
  SecuritySpec security;                ///< DDS-Security (off by default)
  std::vector<std::string> plugins;     ///< resolved plugin paths (relative to the file's folder)
  std::vector<MachineSpec> machines;    ///< in file order; implicit `localhost` (127.0.0.1) when absent
  std::vector<ProcessSpec> processes;   ///< in file order (= start order)
  std::vector<std::string> warnings;    ///< validation warnings, "FILE:LINE:COL: key `K`: warning: ..."
  std::string text;                     ///< the YAML text it was loaded from (a container reloads the same)
  bool embedded = false;                ///< loaded from the embedded default, not from a file

  const MachineSpec* machine(const std::string& name) const;   ///< nullptr if unknown
  const ProcessSpec* process(const std::string& name) const;   ///< nullptr if unknown
};

/// The processes in start order: every process after the ones it depends on, otherwise in file order.
/// (Validation refuses cycles; with one, the processes of the cycle come last in file order.)
std::vector<const ProcessSpec*> start_order(const Composition& c, const std::vector<const ProcessSpec*>& subset);

}  // namespace pbd
