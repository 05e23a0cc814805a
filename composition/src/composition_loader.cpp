// pbd — composition loader and validator. Reads the YAML with yaml-cpp (marks give line/column), checks
// every key, type, parameter, name, machine, remap, QoS profile and topic type, and collects every
// problem before throwing one CompositionError.
#include <pbd/composition_loader.hpp>

#include "qos_profiles.hpp"

#include <fastrtps/config.h>
#include <yaml-cpp/yaml.h>

#include <arpa/inet.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <tuple>
#include <cctype>

namespace fs = std::filesystem;

namespace pbd {

std::string Diagnostic::str() const {
  return where.str() + (severity == Severity::Warning ? ": warning: " : ": ") + message;
}

static std::string join_lines(const std::vector<Diagnostic>& errors) {
  std::string s;
  for (const auto& e : errors) {
    if (!s.empty()) {
      s += "\n";
    }
    s += e.str();
  }
  return s;
}

CompositionError::CompositionError(std::vector<Diagnostic> errors, std::vector<Diagnostic> warnings)
    : ConfigError(join_lines(errors)), errors_(std::move(errors)), warnings_(std::move(warnings)) {}

std::vector<const ProcessSpec*> processes_on(const Composition& c, const std::string& machine) {
  std::vector<const ProcessSpec*> out;
  for (const auto& p : c.processes) {
    if (machine.empty() || p.machine == machine) {
      out.push_back(&p);
    }
  }
  return out;
}

std::vector<TopicUse> composition_topics(const Composition& c, const Registry* registry) {
  const Registry& reg = registry ? *registry : Registry::global();
  std::map<std::string, TopicUse> topics;
  for (const auto& p : c.processes) {
    for (const auto& ci : p.components) {
      const ComponentSpec* spec = reg.find(ci.type);
      if (!spec) {
        continue;
      }
      for (const auto& port : spec->ports) {
        TopicUse& t = topics[ci.topic_of(port)];
        t.topic = ci.topic_of(port);
        TopicEndpoint e{p.name, ci.name, port.name, port.type_name, port.required, port.qos, ""};
        if (auto q = ci.qos_profiles.find(port.name); q != ci.qos_profiles.end()) e.qos_profile = q->second;
        if (port.direction == Direction::Write) {
          if (t.writers.empty()) {
            t.type_name = port.type_name;
          }
          t.writers.push_back(e);
        } else {
          if (t.writers.empty() && t.readers.empty()) {
            t.type_name = port.type_name;
          }
          t.readers.push_back(e);
        }
      }
    }
  }
  std::vector<TopicUse> out;
  for (auto& [name, t] : topics) {
    out.push_back(std::move(t));
  }
  return out;
}

namespace {

std::string join(const std::vector<std::string>& v, const char* sep = ", ") {
  std::string s;
  for (const auto& x : v) {
    if (!s.empty()) {
      s += sep;
    }
    s += x;
  }
  return s;
}

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.15g", v);
  return buf;
}

std::string unit_suffix(const ParamInfo& p) {
  return (p.unit.empty() || p.unit == "1") ? std::string() : " [" + p.unit + "]";
}

bool valid_name(const std::string& s) {
  if (s.empty()) {
    return false;
  }
  for (char ch : s) {
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-' || ch == '.')) {
      return false;
    }
  }
  return true;
}

bool valid_topic(const std::string& s) {
  if (s.empty() || s.front() == '/' || s.back() == '/') {
    return false;
  }
  for (char ch : s) {
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '/' || ch == '-' || ch == '.')) {
      return false;
    }
  }
  return true;
}

/// One map entry: its key text and the key and value nodes.
struct Entry {
  std::string key;
  YAML::Node key_node;
  YAML::Node value;
};

/// The validation pass: every check appends to `errors` / `warnings` and continues.
class Loader {
public:
  Loader(std::string file, std::string base_dir, Registry& reg, bool load_plugins)
      : file_(std::move(file)), base_(std::move(base_dir)), reg_(reg), load_plugins_(load_plugins) {}

  std::vector<Diagnostic> errors;
  std::vector<Diagnostic> warnings;

  Composition run(const std::string& text);
  std::string expand_variables(const std::string& text);

private:
  std::string file_;
  std::string base_;
  Registry& reg_;
  bool load_plugins_;
  std::set<std::string> qos_profiles_;   // profile names found in the QoS file
  qos::ProfileFile profiles_;            // the QoS file's data writer / reader profiles
  std::map<std::string, SourceRef> qos_refs_;   // component.port → where its QoS profile was given
  size_t c_index_ = 0;                   // index (in Composition::processes) of the process being read
  bool have_qos_file_ = false;
  YAML::Node discovery_node_;            // where dds.discovery was written (security refuses `server`)

  SourceRef ref(const YAML::Node& n, const std::string& key) const {
    SourceRef r;
    r.file = file_;
    r.key = key;
    if (n.IsDefined()) {
      const YAML::Mark m = n.Mark();
      if (m.line >= 0) {
        r.line = m.line + 1;
        r.column = m.column + 1;
      }
    }
    return r;
  }
  void error(const SourceRef& r, std::string msg) {
    errors.push_back({Diagnostic::Severity::Error, r, std::move(msg)});
  }
  void error(const YAML::Node& n, const std::string& key, std::string msg) { error(ref(n, key), std::move(msg)); }
  void warn(const SourceRef& r, std::string msg) {
    warnings.push_back({Diagnostic::Severity::Warning, r, std::move(msg)});
  }

  /// Mark of a value, falling back to its key's mark (a null value has no useful mark).
  static const YAML::Node& at(const Entry& e) { return e.value.IsNull() ? e.key_node : e.value; }

  /// The entries of a map, checking that it is a map, that keys are unique and allowed.
  std::vector<Entry> entries(const YAML::Node& node, const YAML::Node& mark_node, const std::string& key,
                             const std::vector<std::string>* allowed) {
    std::vector<Entry> out;
    if (!node.IsDefined() || node.IsNull()) {
      return out;
    }
    if (!node.IsMap()) {
      error(node, key, "expected a map (key: value), got " + kind_of(node));
      (void)mark_node;
      return out;
    }
    std::map<std::string, int> seen;
    for (auto it = node.begin(); it != node.end(); ++it) {
      if (!it->first.IsScalar()) {
        error(it->first, key, "map keys must be plain names");
        continue;
      }
      const std::string k = it->first.Scalar();
      const std::string path = key.empty() ? k : key + "." + k;
      if (allowed && std::find(allowed->begin(), allowed->end(), k) == allowed->end()) {
        error(it->first, path, "unknown key `" + k + "`; allowed keys here: " + join(*allowed));
        continue;
      }
      auto [pos, fresh] = seen.emplace(k, it->first.Mark().line + 1);
      if (!fresh) {
        error(it->first, path, "duplicate key `" + k + "` (first given at line " + std::to_string(pos->second) + ")");
        continue;
      }
      out.push_back({k, it->first, it->second});
    }
    return out;
  }

  static std::string kind_of(const YAML::Node& n) {
    if (n.IsMap()) return "a map";
    if (n.IsSequence()) return "a list";
    if (n.IsNull()) return "nothing";
    return "`" + n.Scalar() + "`";
  }

  bool get_string(const Entry& e, const std::string& key, std::string& out) {
    if (!e.value.IsScalar()) {
      error(at(e), key, "expected a string, got " + kind_of(e.value));
      return false;
    }
    out = e.value.Scalar();
    return true;
  }

  static bool parse_int(const YAML::Node& n, int64_t& out) {
    if (!n.IsScalar() || n.Tag() == "!") {
      return false;
    }
    const std::string& s = n.Scalar();
    if (s.empty()) return false;
    errno = 0;
    char* end = nullptr;
    const long long v = std::strtoll(s.c_str(), &end, 10);
    if (errno != 0 || *end != '\0') return false;
    out = v;
    return true;
  }
  static bool parse_double(const YAML::Node& n, double& out) {
    if (!n.IsScalar() || n.Tag() == "!") {
      return false;
    }
    const std::string& s = n.Scalar();
    if (s.empty()) return false;
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (*end != '\0' || !std::isfinite(v)) return false;
    out = v;
    return true;
  }
  static bool parse_bool(const YAML::Node& n, bool& out) {
    if (!n.IsScalar() || n.Tag() == "!") return false;
    const std::string& s = n.Scalar();
    if (s == "true" || s == "True" || s == "TRUE" || s == "yes" || s == "on") { out = true; return true; }
    if (s == "false" || s == "False" || s == "FALSE" || s == "no" || s == "off") { out = false; return true; }
    return false;
  }

  /// An integer in [lo, hi] (error otherwise, naming the limit).
  bool get_int(const Entry& e, const std::string& key, int64_t lo, int64_t hi, int64_t& out) {
    if (!parse_int(e.value, out)) {
      error(at(e), key, "expected an integer, got " + kind_of(e.value));
      return false;
    }
    if (out < lo) {
      error(at(e), key, "value " + std::to_string(out) + " is below the minimum " + std::to_string(lo));
      return false;
    }
    if (out > hi) {
      error(at(e), key, "value " + std::to_string(out) + " is above the maximum " + std::to_string(hi));
      return false;
    }
    return true;
  }
  /// A number in [lo, hi] (lo_open: strictly above lo).
  bool get_double(const Entry& e, const std::string& key, double lo, bool lo_open, double hi, const char* unit,
                  double& out) {
    if (!parse_double(e.value, out)) {
      error(at(e), key, "expected a number [" + std::string(unit) + "], got " + kind_of(e.value));
      return false;
    }
    if (lo_open ? !(out > lo) : out < lo) {
      error(at(e), key, "value " + num(out) + " must be " + (lo_open ? "above " : "at least ") + num(lo) + " " + unit);
      return false;
    }
    if (out > hi) {
      error(at(e), key, "value " + num(out) + " is above the maximum " + num(hi) + " " + unit);
      return false;
    }
    return true;
  }

  std::string resolve(const std::string& p) const {
    fs::path path(p);
    if (path.is_relative() && !base_.empty()) {
      path = fs::path(base_) / path;
    }
    return path.lexically_normal().string();
  }

  void read_dds(const Entry& e, Composition& c, std::map<std::string, YAML::Node>& later);
  void read_plugins(const Entry& e, Composition& c);
  void read_security(const Entry& e, Composition& c);
  bool read_topic_list(const Entry& e, const std::string& key, std::vector<std::string>& out);
  void read_grant(const Entry& e, const std::string& key, TopicGrant& g, std::string* machine);
  void check_security(Composition& c, const YAML::Node& root);
  std::map<std::string, YAML::Node> grant_nodes_;   // security.grants.PROCESS → where
  void read_machines(const Entry& e, Composition& c);
  void read_process(const YAML::Node& n, size_t index, Composition& c,
                    std::map<std::string, SourceRef>& component_names, std::map<std::string, SourceRef>& process_names,
                    std::map<std::string, SourceRef>& port_refs);
  void read_restart(const Entry& e, const std::string& key, RestartPolicy& r);
  void read_recovery(const Entry& e, const std::string& key, RecoveryPolicy& r);
  /// The keys `restart:` and `recovery:` share: a count limit, window_s, backoff_initial_s, backoff_max_s.
  struct Backoff {
    const char* count_key;   ///< "max_restarts" / "max_attempts"
    int& count;
    double& window_s;
    double& initial_s;
    double& max_s;
    YAML::Node max_node;     ///< where backoff_max_s was written (for the consistency error)
    bool have_max = false;
  };
  /// Reads field `f` if it is one of b's keys (true), else leaves it to the caller (false).
  bool read_backoff_key(const Entry& f, const std::string& k, Backoff& b);
  void check_backoff(const Entry& e, const std::string& key, const Backoff& b);
  void read_clock(const Entry& e, const std::string& key, ClockSpec& c);
  void read_realtime(const Entry& e, const std::string& key, RealtimeSpec& r);
  void read_component(const YAML::Node& n, const std::string& key, ComponentInstance& ci,
                      std::map<std::string, SourceRef>& port_refs);
  bool read_param(const YAML::Node& v, const std::string& key, const ParamInfo& info, ParamValue& out);
  bool check_param_number(const YAML::Node& v, const std::string& key, const ParamInfo& info, double x);
  bool check_param_choice(const YAML::Node& v, const std::string& key, const ParamInfo& info, const std::string& s);
  void check_topics(const Composition& c, const std::map<std::string, SourceRef>& port_refs);
  void read_command(const Entry& e, const std::string& key, ProcessSpec& p);
  void read_env(const Entry& e, const std::string& key, ProcessSpec& p);
  void read_depends_on(const Entry& e, const std::string& key, ProcessSpec& p);
  void read_ready(const Entry& e, const std::string& key, ReadySpec& r);
  void check_dependencies(const Composition& c);
  /// Where each depends_on entry was written, by process index: (dependency, ref).
  std::vector<std::vector<std::pair<std::string, SourceRef>>> deps_by_index_;
};

void Loader::read_dds(const Entry& e, Composition& c, std::map<std::string, YAML::Node>& later) {
  static const std::vector<std::string> allowed{"domain", "discovery", "server", "qos", "lease_announcement_s",
                                                "transport"};
  c.dds.where = ref(e.key_node, "dds");
  for (const auto& d : entries(e.value, e.key_node, "dds", &allowed)) {
    const std::string key = "dds." + d.key;
    if (d.key == "domain") {
      int64_t v = 0;
      if (get_int(d, key, 0, 232, v)) c.dds.domain = static_cast<int>(v);
    } else if (d.key == "discovery") {
      discovery_node_ = at(d);
      std::string s;
      if (get_string(d, key, s)) {
        if (s == "multicast") c.dds.discovery = DiscoveryMode::Multicast;
        else if (s == "unicast") c.dds.discovery = DiscoveryMode::Unicast;
        else if (s == "server") c.dds.discovery = DiscoveryMode::Server;
        else error(at(d), key, "unknown discovery mode `" + s + "`; allowed: multicast, unicast, server");
      }
    } else if (d.key == "server") {
      later["server"] = d.key_node;
      static const std::vector<std::string> sallowed{"machine", "port"};
      for (const auto& s : entries(d.value, d.key_node, key, &sallowed)) {
        const std::string skey = key + "." + s.key;
        if (s.key == "machine") {
          if (get_string(s, skey, c.dds.server_machine)) later["server.machine"] = at(s);
        } else {
          int64_t v = 0;
          if (get_int(s, skey, 1, 65535, v)) c.dds.server_port = static_cast<int>(v);
        }
      }
    } else if (d.key == "qos") {
      std::string s;
      if (get_string(d, key, s)) {
        c.dds.qos_file = resolve(s);
        have_qos_file_ = true;
        std::ifstream in(c.dds.qos_file);
        if (!in) {
          error(at(d), key, "QoS file `" + s + "` not found (looked for " + c.dds.qos_file + ")");
        } else {
          // The profiles, parsed as XML: their names (for `qos:` overrides) and the QoS that decides
          // whether the composition's writers and readers match.
          profiles_ = qos::parse_profiles(c.dds.qos_file);
          for (const auto& msg : profiles_.errors) error(at(d), key, "QoS file " + msg);
          qos_profiles_.insert(profiles_.names.begin(), profiles_.names.end());
        }
      }
    } else if (d.key == "transport") {
      static const std::vector<std::string> tallowed{"shared_memory", "shm_segment_bytes", "socket_buffer_bytes",
                                                     "async_publishing"};
      for (const auto& t : entries(d.value, d.key_node, key, &tallowed)) {
        const std::string tkey = key + "." + t.key;
        int64_t v = 0;
        if (t.key == "shared_memory") {
          bool b = true;
          if (!t.value.IsScalar() || !parse_bool(t.value, b)) {
            error(at(t), tkey, "expected true or false");
          } else {
            c.dds.transport.shared_memory = b;
          }
        } else if (t.key == "shm_segment_bytes") {
          if (get_int(t, tkey, 65536, int64_t{1} << 31, v)) c.dds.transport.shm_segment_bytes = v;
        } else if (t.key == "socket_buffer_bytes") {
          if (get_int(t, tkey, 65536, int64_t{1} << 30, v)) c.dds.transport.socket_buffer_bytes = v;
        } else {
          // async_publishing: true | { bytes_per_period: N, period_ms: M }
          bool b = false;
          if (t.value.IsScalar() && parse_bool(t.value, b)) {
            c.dds.transport.async_publishing = b;
            continue;
          }
          static const std::vector<std::string> aallowed{"bytes_per_period", "period_ms"};
          c.dds.transport.async_publishing = true;
          for (const auto& a : entries(t.value, t.key_node, tkey, &aallowed)) {
            const std::string akey = tkey + "." + a.key;
            if (a.key == "bytes_per_period") {
              if (get_int(a, akey, 1024, int64_t{1} << 31, v)) c.dds.transport.flow_bytes_per_period = v;
            } else if (get_int(a, akey, 1, 10000, v)) {
              c.dds.transport.flow_period_ms = v;
            }
          }
        }
      }
    } else if (d.key == "lease_announcement_s") {
      double v = 0;
      if (get_double(d, key, 0.0, true, 60.0, "s", v)) c.dds.lease_announcement_s = v;
    }
  }
}

bool Loader::read_topic_list(const Entry& e, const std::string& key, std::vector<std::string>& out) {
  if (e.value.IsScalar()) {
    out.push_back(e.value.Scalar());
    return true;
  }
  if (!e.value.IsSequence()) {
    error(at(e), key, "expected a topic name or pattern, or a list of them, got " + kind_of(e.value));
    return false;
  }
  for (size_t i = 0; i < e.value.size(); ++i) {
    const YAML::Node n = e.value[i];
    if (!n.IsScalar() || n.Scalar().empty()) {
      error(n, key + "[" + std::to_string(i) + "]", "expected a topic name or pattern, got " + kind_of(n));
      continue;
    }
    out.push_back(n.Scalar());
  }
  return true;
}

void Loader::read_grant(const Entry& e, const std::string& key, TopicGrant& g, std::string* machine) {
  std::vector<std::string> allowed{"writes", "reads"};
  if (machine) allowed.push_back("machine");
  g.where = ref(e.key_node, key);
  for (const auto& f : entries(e.value, e.key_node, key, &allowed)) {
    const std::string k = key + "." + f.key;
    if (f.key == "writes") read_topic_list(f, k, g.writes);
    else if (f.key == "reads") read_topic_list(f, k, g.reads);
    else if (get_string(f, k, *machine)) grant_nodes_[key + ".machine"] = at(f);
  }
}

/// `security:` (docs/security.md): keystore, protect, default, command_topics, grants, identities, validity_days.
void Loader::read_security(const Entry& e, Composition& c) {
  static const std::vector<std::string> allowed{"enabled", "keystore", "protect", "default", "command_topics",
                                                "grants", "identities", "validity_days"};
  SecuritySpec& s = c.security;
  s.where = ref(e.key_node, "security");
  s.enabled = true;
  bool have_keystore = false;
  auto protection = [&](const Entry& f, const std::string& key, Protection& out) {
    std::string v;
    if (!get_string(f, key, v)) return;
    if (v == "none") out = Protection::None;
    else if (v == "sign") out = Protection::Sign;
    else if (v == "encrypt") out = Protection::Encrypt;
    else error(at(f), key, "unknown protection `" + v + "`; allowed: none, sign, encrypt");
  };
  for (const auto& f : entries(e.value, e.key_node, "security", &allowed)) {
    const std::string key = "security." + f.key;
    if (f.key == "enabled") {
      bool b = true;
      if (!f.value.IsScalar() || !parse_bool(f.value, b)) error(at(f), key, "expected true or false");
      else s.enabled = b;
    } else if (f.key == "keystore") {
      std::string v;
      if (get_string(f, key, v)) {
        s.keystore = resolve(v);
        have_keystore = true;
      }
    } else if (f.key == "default") {
      protection(f, key, s.default_protection);
    } else if (f.key == "validity_days") {
      int64_t v = 0;
      if (get_int(f, key, 1, 3650, v)) s.validity_days = static_cast<int>(v);
    } else if (f.key == "command_topics") {
      s.command_topics.clear();
      read_topic_list(f, key, s.command_topics);
    } else if (f.key == "protect") {
      // protect: { "robot/*": encrypt, "system/*": sign }   (in order; the first match decides)
      if (!f.value.IsMap()) {
        error(at(f), key, "expected a map of topic (or pattern) → none | sign | encrypt, got " + kind_of(f.value));
        continue;
      }
      for (const auto& t : entries(f.value, f.key_node, key, nullptr)) {
        TopicProtection tp;
        tp.pattern = t.key;
        tp.where = ref(t.key_node, key + "." + t.key);
        protection(t, key + "." + t.key, tp.protection);
        s.protect.push_back(tp);
      }
    } else if (f.key == "grants") {
      for (const auto& g : entries(f.value, f.key_node, key, nullptr)) {
        grant_nodes_[g.key] = g.key_node;
        read_grant(g, key + "." + g.key, s.grants[g.key], nullptr);
      }
    } else if (f.key == "identities") {
      for (const auto& g : entries(f.value, f.key_node, key, nullptr)) {
        ExtraIdentity x;
        x.name = g.key;
        x.where = ref(g.key_node, key + "." + g.key);
        if (!valid_name(g.key)) error(g.key_node, key + "." + g.key, "an identity name is letters, digits, `_`, `-`, `.`");
        read_grant(g, key + "." + g.key, x.grant, &x.machine);
        s.identities.push_back(x);
      }
    }
  }
  if (s.enabled && !have_keystore) {
    error(e.key_node, "security.keystore", "missing: security needs a keystore folder (`keystore: keys/NAME`)");
  }
}

void Loader::check_security(Composition& c, const YAML::Node& root) {
  (void)root;
  SecuritySpec& s = c.security;
  if (!s.enabled) return;
  if (c.dds.discovery == DiscoveryMode::Server) {
    // Fast DDS 2.9 has no secure discovery server (Fast DDS 2.10 added it): `fastdds discovery` given an
    // identity authenticates, takes a GUID prefix derived from its certificate (not the one clients are
    // configured with) and relays no endpoint between authenticated clients (docs/security.md).
    error(discovery_node_, "dds.discovery",
          "`server` cannot be used with `security:` (line " + std::to_string(s.where.line) + "): Fast DDS " +
              FASTRTPS_VERSION_STR + " has no secure discovery server (it came with Fast DDS 2.10), so the "
              "server would relay nothing between the lab's authenticated participants; use `discovery: unicast` "
              "(no multicast needed, every machine's address is in `machines:`) or `multicast` "
              "(docs/security.md, \"The discovery server\")");
  }
  for (const auto& [proc, g] : s.grants) {
    const ProcessSpec* p = c.process(proc);
    if (!p) {
      std::string known;
      for (const auto& x : c.processes) known += (known.empty() ? "" : ", ") + x.name;
      error(grant_nodes_[proc], "security.grants." + proc, "unknown process `" + proc + "`; processes: " + known);
    } else if (p->is_command()) {
      error(grant_nodes_[proc], "security.grants." + proc,
            "process `" + proc + "` runs a command, not pbd components: it has no pbd identity");
    }
  }
  std::set<std::string> names;
  for (const auto& p : c.processes) names.insert(p.name);
  for (const auto& m : c.machines) names.insert("launcher." + m.name);
  for (const auto& x : s.identities) {
    if (!names.insert(x.name).second) {
      error(x.where, "identity `" + x.name + "` has the name of a process or launcher identity (or is given twice)");
    }
    if (x.machine.empty()) {
      error(x.where, "missing `machine`: the machine where the identity's private key is made and used");
    } else if (!c.machine(x.machine)) {
      error(grant_nodes_[x.where.key + ".machine"], x.where.key + ".machine", "unknown machine `" + x.machine + "`");
    }
  }
}

void Loader::read_plugins(const Entry& e, Composition& c) {
  if (!e.value.IsSequence()) {
    error(at(e), "plugins", "expected a list of plugin files, got " + kind_of(e.value));
    return;
  }
  for (size_t i = 0; i < e.value.size(); ++i) {
    const YAML::Node n = e.value[i];
    const std::string key = "plugins[" + std::to_string(i) + "]";
    if (!n.IsScalar()) {
      error(n, key, "expected a plugin file path, got " + kind_of(n));
      continue;
    }
    const std::string path = resolve(n.Scalar());
    if (!fs::exists(path)) {
      error(n, key, "plugin file `" + n.Scalar() + "` not found (looked for " + path + ")");
      continue;
    }
    c.plugins.push_back(path);
    if (load_plugins_) {
      try {
        reg_.load_plugin(path);
      } catch (const std::exception& ex) {
        error(n, key, std::string("cannot load plugin: ") + ex.what());
      }
    }
  }
}

void Loader::read_machines(const Entry& e, Composition& c) {
  static const std::vector<std::string> allowed{"address"};
  for (const auto& m : entries(e.value, e.key_node, "machines", nullptr)) {
    const std::string key = "machines." + m.key;
    MachineSpec ms;
    ms.name = m.key;
    ms.where = ref(m.key_node, key);
    if (!valid_name(m.key)) {
      error(m.key_node, key, "machine name `" + m.key + "` may contain only letters, digits, '_', '-', '.'");
    }
    bool have_address = false;
    if (!m.value.IsMap()) {
      error(at(m), key, "expected a map {address: IPv4}, got " + kind_of(m.value));
    } else {
      for (const auto& a : entries(m.value, m.key_node, key, &allowed)) {
        std::string s;
        if (get_string(a, key + ".address", s)) {
          have_address = true;
          in_addr addr{};
          if (inet_pton(AF_INET, s.c_str(), &addr) != 1) {
            error(at(a), key + ".address", "bad address `" + s + "`: expected an IPv4 address such as 192.168.1.10");
          }
          ms.address = s;
        }
      }
      if (!have_address) {
        error(m.key_node, key + ".address", "missing: every machine needs an IPv4 `address`");
      }
    }
    c.machines.push_back(ms);
  }
}

bool Loader::read_backoff_key(const Entry& f, const std::string& k, Backoff& b) {
  if (f.key == b.count_key) {
    int64_t v = 0;
    if (get_int(f, k, 0, 1000000, v)) b.count = static_cast<int>(v);
  } else if (f.key == "window_s") {
    get_double(f, k, 0.0, true, 1e9, "s", b.window_s);
  } else if (f.key == "backoff_initial_s") {
    get_double(f, k, 0.0, false, 3600.0, "s", b.initial_s);
  } else if (f.key == "backoff_max_s") {
    if (get_double(f, k, 0.0, false, 3600.0, "s", b.max_s)) {
      b.max_node = at(f);
      b.have_max = true;
    }
  } else {
    return false;
  }
  return true;
}

void Loader::check_backoff(const Entry& e, const std::string& key, const Backoff& b) {
  if (b.max_s < b.initial_s) {
    error(b.have_max ? b.max_node : e.key_node, key + ".backoff_max_s",
          "backoff_max_s " + num(b.max_s) + " s is below backoff_initial_s " + num(b.initial_s) + " s");
  }
}

void Loader::read_recovery(const Entry& e, const std::string& key, RecoveryPolicy& r) {
  static const std::vector<std::string> allowed{"max_attempts", "window_s", "backoff_initial_s", "backoff_max_s"};
  Backoff b{"max_attempts", r.max_attempts, r.window_s, r.backoff_initial_s, r.backoff_max_s, {}, false};
  for (const auto& f : entries(e.value, e.key_node, key, &allowed)) {
    read_backoff_key(f, key + "." + f.key, b);
  }
  check_backoff(e, key, b);
}

void Loader::read_clock(const Entry& e, const std::string& key, ClockSpec& c) {
  auto parse_kind = [&](const Entry& w, const std::string& k) {
    std::string s;
    if (!get_string(w, k, s)) return;
    if (s == "system") c.kind = ClockKind::System;
    else if (s == "topic") c.kind = ClockKind::Topic;
    else error(at(w), k, "unknown clock `" + s + "`; allowed: system, topic");
  };
  if (e.value.IsScalar()) {
    parse_kind(e, key);
    return;
  }
  static const std::vector<std::string> allowed{"kind", "topic", "lost_after_s"};
  for (const auto& f : entries(e.value, e.key_node, key, &allowed)) {
    const std::string k = key + "." + f.key;
    if (f.key == "kind") {
      parse_kind(f, k);
    } else if (f.key == "topic") {
      if (get_string(f, k, c.topic) && !valid_topic(c.topic)) {
        error(at(f), k, "bad topic name `" + c.topic + "`");
      }
    } else if (f.key == "lost_after_s") {
      get_double(f, k, 0.0, true, 3600.0, "s", c.lost_after_s);
    }
  }
}

void Loader::read_realtime(const Entry& e, const std::string& key, RealtimeSpec& r) {
  static const std::vector<std::string> allowed{"priority", "cpus"};
  for (const auto& f : entries(e.value, e.key_node, key, &allowed)) {
    const std::string k = key + "." + f.key;
    if (f.key == "priority") {
      int64_t v = 0;
      if (get_int(f, k, 0, 99, v)) r.priority = static_cast<int>(v);
    } else if (f.key == "cpus") {
      if (!f.value.IsSequence()) {
        error(at(f), k, "expected a list of CPU numbers, got " + kind_of(f.value));
        continue;
      }
      for (size_t i = 0; i < f.value.size(); ++i) {
        int64_t v = 0;
        if (!parse_int(f.value[i], v) || v < 0 || v > 1023) {
          error(f.value[i], k + "[" + std::to_string(i) + "]", "expected a CPU number 0..1023, got " + kind_of(f.value[i]));
        } else {
          r.cpus.push_back(static_cast<int>(v));
        }
      }
    }
  }
}

void Loader::read_restart(const Entry& e, const std::string& key, RestartPolicy& r) {
  auto parse_when = [&](const Entry& w, const std::string& k) {
    std::string s;
    if (!get_string(w, k, s)) return;
    if (s == "never") r.when = RestartPolicy::When::Never;
    else if (s == "on-failure") r.when = RestartPolicy::When::OnFailure;
    else if (s == "always") r.when = RestartPolicy::When::Always;
    else error(at(w), k, "unknown restart policy `" + s + "`; allowed: never, on-failure, always");
  };
  if (e.value.IsScalar()) {
    parse_when(e, key);
    return;
  }
  static const std::vector<std::string> allowed{"when", "max_restarts", "window_s", "backoff_initial_s", "backoff_max_s"};
  Backoff b{"max_restarts", r.max_restarts, r.window_s, r.backoff_initial_s, r.backoff_max_s, {}, false};
  for (const auto& f : entries(e.value, e.key_node, key, &allowed)) {
    const std::string k = key + "." + f.key;
    if (f.key == "when") {
      parse_when(f, k);
    } else {
      read_backoff_key(f, k, b);
    }
  }
  check_backoff(e, key, b);
}

bool Loader::check_param_number(const YAML::Node& v, const std::string& key, const ParamInfo& info, double x) {
  if (info.min && x < *info.min) {
    error(v, key, "value " + num(x) + " is below the minimum " + num(*info.min) + unit_suffix(info) + " of `" + info.name + "`");
    return false;
  }
  if (info.max && x > *info.max) {
    error(v, key, "value " + num(x) + " is above the maximum " + num(*info.max) + unit_suffix(info) + " of `" + info.name + "`");
    return false;
  }
  return true;
}

bool Loader::check_param_choice(const YAML::Node& v, const std::string& key, const ParamInfo& info, const std::string& s) {
  if (!info.choices.empty() && std::find(info.choices.begin(), info.choices.end(), s) == info.choices.end()) {
    error(v, key, "value `" + s + "` is not one of the choices of `" + info.name + "`: " + join(info.choices));
    return false;
  }
  return true;
}

bool Loader::read_param(const YAML::Node& v, const std::string& key, const ParamInfo& info, ParamValue& out) {
  auto mistyped = [&](const std::string& expected) {
    error(v, key, "parameter `" + info.name + "` expects " + expected + ", got " + kind_of(v) +
                      (v.IsScalar() && v.Tag() == "!" ? " (a quoted string)" : ""));
    return false;
  };
  switch (info.kind) {
    case ParamKind::Bool: {
      bool b = false;
      if (!parse_bool(v, b)) return mistyped("a bool (true/false)");
      out = b;
      return true;
    }
    case ParamKind::Int: {
      int64_t i = 0;
      if (!parse_int(v, i)) {
        double d = 0;
        return mistyped(parse_double(v, d) ? "an integer (no fraction)" : "an integer");
      }
      if (!check_param_number(v, key, info, static_cast<double>(i))) return false;
      out = i;
      return true;
    }
    case ParamKind::Double: {
      double d = 0;
      if (!parse_double(v, d)) return mistyped("a number" + unit_suffix(info));
      if (!check_param_number(v, key, info, d)) return false;
      out = d;
      return true;
    }
    case ParamKind::String: {
      if (!v.IsScalar()) return mistyped("a string");
      if (!check_param_choice(v, key, info, v.Scalar())) return false;
      out = v.Scalar();
      return true;
    }
    case ParamKind::DoubleList: {
      if (!v.IsSequence()) return mistyped("a list of numbers" + unit_suffix(info));
      std::vector<double> xs;
      bool ok = true;
      for (size_t i = 0; i < v.size(); ++i) {
        double d = 0;
        const std::string k = key + "[" + std::to_string(i) + "]";
        if (!parse_double(v[i], d)) {
          error(v[i], k, "parameter `" + info.name + "` expects a list of numbers, element " + std::to_string(i) +
                             " is " + kind_of(v[i]));
          ok = false;
          continue;
        }
        ok = check_param_number(v[i], k, info, d) && ok;
        xs.push_back(d);
      }
      if (ok) out = xs;
      return ok;
    }
    case ParamKind::StringList: {
      if (!v.IsSequence()) return mistyped("a list of strings");
      std::vector<std::string> xs;
      bool ok = true;
      for (size_t i = 0; i < v.size(); ++i) {
        const std::string k = key + "[" + std::to_string(i) + "]";
        if (!v[i].IsScalar()) {
          error(v[i], k, "parameter `" + info.name + "` expects a list of strings, element " + std::to_string(i) +
                             " is " + kind_of(v[i]));
          ok = false;
          continue;
        }
        ok = check_param_choice(v[i], k, info, v[i].Scalar()) && ok;
        xs.push_back(v[i].Scalar());
      }
      if (ok) out = xs;
      return ok;
    }
  }
  return false;
}

void Loader::read_component(const YAML::Node& n, const std::string& key, ComponentInstance& ci,
                            std::map<std::string, SourceRef>& port_refs) {
  static const std::vector<std::string> allowed{"type", "name", "params", "remap", "qos"};
  ci.where = ref(n, key);
  if (!n.IsMap()) {
    error(n, key, "expected a component {type, name, params, remap, qos}, got " + kind_of(n));
    return;
  }
  const auto fields = entries(n, n, key, &allowed);
  const Entry* params = nullptr;
  const Entry* remap = nullptr;
  const Entry* qos = nullptr;
  for (const auto& f : fields) {
    const std::string k = key + "." + f.key;
    if (f.key == "type") {
      get_string(f, k, ci.type);
    } else if (f.key == "name") {
      if (get_string(f, k, ci.name) && !valid_name(ci.name)) {
        error(at(f), k, "component name `" + ci.name + "` may contain only letters, digits, '_', '-', '.'");
      }
    } else if (f.key == "params") {
      params = &f;
    } else if (f.key == "remap") {
      remap = &f;
    } else if (f.key == "qos") {
      qos = &f;
    }
  }
  if (ci.type.empty()) {
    error(n, key + ".type", "missing: every component needs a `type`");
    return;
  }
  if (ci.name.empty()) {
    ci.name = ci.type;
  }
  const ComponentSpec* spec = reg_.find(ci.type);
  if (!spec) {
    const auto types = reg_.types();
    const Entry* t = nullptr;
    for (const auto& f : fields) {
      if (f.key == "type") t = &f;
    }
    error(t ? at(*t) : n, key + ".type",
          "unknown component type `" + ci.type + "`; " +
              (types.empty() ? std::string("no component types are registered")
                             : "registered types: " + join(types)));
    return;
  }
  // Parameters: check those given, fill in the declared defaults for the rest.
  if (params) {
    std::vector<std::string> declared;
    for (const auto& p : spec->params) declared.push_back(p.name);
    for (const auto& p : entries(params->value, params->key_node, key + ".params", nullptr)) {
      const std::string k = key + ".params." + p.key;
      const ParamInfo* info = spec->find_param(p.key);
      if (!info) {
        error(p.key_node, k, "unknown parameter `" + p.key + "` of component type `" + ci.type + "`; " +
                                 (declared.empty() ? std::string("it declares no parameters")
                                                   : "declared parameters: " + join(declared)));
        continue;
      }
      ParamValue v;
      if (read_param(at(p), k, *info, v)) {
        ci.params[p.key] = v;
        ci.param_where[p.key] = ref(at(p), k);
      }
    }
  }
  for (const auto& p : spec->params) {
    ci.params.emplace(p.name, p.default_value);
  }
  // Remaps: a key is a port name or a port's logical topic.
  if (remap) {
    for (const auto& r : entries(remap->value, remap->key_node, key + ".remap", nullptr)) {
      const std::string k = key + ".remap." + r.key;
      bool known = false;
      for (const auto& port : spec->ports) {
        if (port.name == r.key || port.topic == r.key) known = true;
      }
      if (!known) {
        std::vector<std::string> names;
        for (const auto& port : spec->ports) names.push_back(port.name + " (" + port.topic + ")");
        error(r.key_node, k, "remap of unknown port or topic `" + r.key + "` of component type `" + ci.type + "`; " +
                                 (names.empty() ? std::string("it has no ports") : "ports: " + join(names)));
        continue;
      }
      std::string to;
      if (!get_string(r, k, to)) continue;
      if (!valid_topic(to)) {
        error(at(r), k, "bad topic name `" + to + "`: use letters, digits, '_', '-', '.', '/' (not at either end)");
        continue;
      }
      ci.remaps[r.key] = to;
      for (const auto& port : spec->ports) {
        if (port.name == r.key || (port.topic == r.key && !ci.remaps.count(port.name))) {
          port_refs[ci.name + "." + port.name] = ref(at(r), k);
        }
      }
    }
  }
  // QoS overrides: port → profile of the QoS file.
  if (qos) {
    for (const auto& q : entries(qos->value, qos->key_node, key + ".qos", nullptr)) {
      const std::string k = key + ".qos." + q.key;
      if (!spec->find_port(q.key)) {
        std::vector<std::string> names;
        for (const auto& port : spec->ports) names.push_back(port.name);
        error(q.key_node, k, "QoS override of unknown port `" + q.key + "` of component type `" + ci.type + "`; ports: " +
                                 join(names));
        continue;
      }
      std::string profile;
      if (!get_string(q, k, profile)) continue;
      if (!have_qos_file_) {
        error(at(q), k, "QoS profile `" + profile + "` given but the composition names no QoS file (dds.qos)");
        continue;
      }
      if (!qos_profiles_.empty() && !qos_profiles_.count(profile)) {
        std::vector<std::string> names(qos_profiles_.begin(), qos_profiles_.end());
        error(at(q), k, "QoS profile `" + profile + "` is not in the QoS file; its profiles: " + join(names));
        continue;
      }
      const PortInfo* port = spec->find_port(q.key);
      auto ep = profiles_.endpoints.find(profile);
      const bool output = port->direction == Direction::Write;
      if (ep == profiles_.endpoints.end() && !qos_profiles_.empty()) {
        error(at(q), k, "QoS profile `" + profile + "` is not a " + (output ? "data_writer" : "data_reader") +
                            " profile (port `" + q.key + "` is an " + (output ? "output" : "input") + ")");
        continue;
      }
      if (ep != profiles_.endpoints.end() && ep->second.writer != output) {
        error(at(q), k, "QoS profile `" + profile + "` is a " + (ep->second.writer ? "data_writer" : "data_reader") +
                            " profile but port `" + q.key + "` is an " + (output ? "output (needs a data_writer profile)"
                                                                                  : "input (needs a data_reader profile)"));
        continue;
      }
      ci.qos_profiles[q.key] = profile;
      qos_refs_[ci.name + "." + q.key] = ref(at(q), k);
    }
  }
}

void Loader::read_process(const YAML::Node& n, size_t index, Composition& c,
                          std::map<std::string, SourceRef>& component_names,
                          std::map<std::string, SourceRef>& process_names, std::map<std::string, SourceRef>& port_refs) {
  static const std::vector<std::string> allowed{"name",     "machine",  "restart", "on_component_error", "recovery",
                                                "clock",    "realtime", "components", "command", "env",
                                                "cwd",      "depends_on", "ready", "ends_launch"};
  const std::string key = "processes[" + std::to_string(index) + "]";
  ProcessSpec p;
  p.where = ref(n, key);
  if (!n.IsMap()) {
    error(n, key, "expected a process {name, machine, restart, components}, got " + kind_of(n));
    return;
  }
  const Entry* comps = nullptr;
  const Entry* machine = nullptr;
  const Entry* command = nullptr;
  const Entry* ends_launch = nullptr;
  const Entry* restart = nullptr;
  std::vector<const Entry*> pbd_only;   // keys that only a pbd (components) process may have
  const auto fields = entries(n, n, key, &allowed);
  for (const auto& f : fields) {
    const std::string k = key + "." + f.key;
    if (f.key == "name") {
      if (get_string(f, k, p.name)) {
        if (!valid_name(p.name)) {
          error(at(f), k, "process name `" + p.name + "` may contain only letters, digits, '_', '-', '.'");
        }
        auto [it, fresh] = process_names.emplace(p.name, ref(at(f), k));
        if (!fresh) {
          error(at(f), k, "duplicate process name `" + p.name + "` (first used at line " + std::to_string(it->second.line) + ")");
        }
      }
    } else if (f.key == "machine") {
      machine = &f;
      get_string(f, k, p.machine);
    } else if (f.key == "restart") {
      read_restart(f, k, p.restart);
    } else if (f.key == "on_component_error") {
      std::string s;
      if (get_string(f, k, s)) {
        if (s == "recover") p.on_component_error = ErrorPolicy::Recover;
        else if (s == "exit") p.on_component_error = ErrorPolicy::Exit;
        else if (s == "stay") p.on_component_error = ErrorPolicy::Stay;
        else error(at(f), k, "unknown policy `" + s + "`; allowed: recover, exit, stay");
      }
    } else if (f.key == "recovery") {
      read_recovery(f, k, p.recovery);
    } else if (f.key == "clock") {
      read_clock(f, k, p.clock);
    } else if (f.key == "realtime") {
      read_realtime(f, k, p.realtime);
    } else if (f.key == "components") {
      comps = &f;
    } else if (f.key == "command") {
      command = &f;
      read_command(f, k, p);
    } else if (f.key == "env") {
      read_env(f, k, p);
    } else if (f.key == "cwd") {
      std::string d;
      if (get_string(f, k, d)) {
        p.cwd = resolve(d);
        std::error_code ec;
        if (!fs::is_directory(p.cwd, ec)) error(at(f), k, "working directory `" + d + "` does not exist (looked for " + p.cwd + ")");
      }
    } else if (f.key == "depends_on") {
      read_depends_on(f, k, p);
    } else if (f.key == "ready") {
      read_ready(f, k, p.ready);
    } else if (f.key == "ends_launch") {
      ends_launch = &f;
      if (!f.value.IsScalar() || !parse_bool(f.value, p.ends_launch)) {
        error(at(f), k, "expected true or false (true: this process ending ends the launch), got " +
                            (f.value.IsScalar() ? "`" + f.value.Scalar() + "`" : kind_of(f.value)));
      }
    }
    if (f.key == "restart") restart = &f;
    if (f.key == "on_component_error" || f.key == "recovery" || f.key == "clock") pbd_only.push_back(&f);
  }
  if (command) {
    for (const Entry* f : pbd_only) {
      error(f->key_node, key + "." + f->key, "`" + f->key + "` applies to processes of components, not to a `command` process");
    }
    if (comps) error(comps->key_node, key + ".components", "a process has either `components` or a `command`, not both");
  } else {
    static const char* command_only[] = {"env", "cwd"};
    for (const auto& f : fields) {
      for (const char* c_only : command_only) {
        if (f.key == c_only) error(f.key_node, key + "." + f.key, "`" + f.key + "` applies to a `command` process only");
      }
      if (f.key == "ready" && (!p.ready.topic.empty() || p.ready.tcp_port > 0)) {
        error(f.key_node, key + ".ready", "`ready: { tcp | topic }` applies to a `command` process; a process of components "
                                          "is ready when its components are configured (only `timeout_s` may be given)");
      }
    }
  }
  if (p.name.empty()) {
    error(n, key + ".name", "missing: every process needs a `name`");
  }
  if (p.ends_launch && p.restart.when == RestartPolicy::When::Always) {
    // It would never end for good before its restarts are used up: the setting would be a slow failure.
    error(restart ? at(*restart) : at(*ends_launch), key + (restart ? ".restart" : ".ends_launch"),
          "`ends_launch: true` needs a process that ends: `restart: always` restarts it after every exit "
          "(use `never`, or `on-failure` to restart it only after a failure)");
  }
  std::vector<std::string> machine_names;
  for (const auto& m : c.machines) machine_names.push_back(m.name);
  if (!machine) {
    if (c.machines.size() == 1) {
      p.machine = c.machines.front().name;
    } else {
      error(n, key + ".machine", "missing: with several machines every process names its `machine`: " + join(machine_names));
    }
  } else if (!p.machine.empty() && !c.machine(p.machine)) {
    error(at(*machine), key + ".machine", "unknown machine `" + p.machine + "`; machines: " + join(machine_names));
  }
  if (command) {
    // an external program: no components
  } else if (!comps || !comps->value.IsSequence() || comps->value.size() == 0) {
    error(comps ? at(*comps) : n, key + ".components",
          "expected a non-empty list of components (or a `command: [program, args...]`)");
  } else {
    for (size_t j = 0; j < comps->value.size(); ++j) {
      const std::string ck = key + ".components[" + std::to_string(j) + "]";
      ComponentInstance ci;
      read_component(comps->value[j], ck, ci, port_refs);
      if (ci.name.empty()) continue;
      auto [it, fresh] = component_names.emplace(ci.name, ci.where);
      if (!fresh) {
        error(ci.where, "duplicate component name `" + ci.name + "` (first used at line " +
                            std::to_string(it->second.line) + ", key `" + it->second.key +
                            "`); give one of them a `name`");
      }
      p.components.push_back(std::move(ci));
    }
  }
  c.processes.push_back(std::move(p));
}

void Loader::read_command(const Entry& e, const std::string& key, ProcessSpec& p) {
  if (!e.value.IsSequence() || e.value.size() == 0) {
    error(at(e), key, "expected a non-empty list [program, arg, ...], got " + kind_of(e.value));
    return;
  }
  for (size_t i = 0; i < e.value.size(); ++i) {
    const YAML::Node& a = e.value[i];
    const std::string k = key + "[" + std::to_string(i) + "]";
    if (!a.IsScalar()) {
      error(a, k, "expected a string (one argument), got " + kind_of(a));
      continue;
    }
    p.command.push_back(a.Scalar());
  }
  if (!p.command.empty() && p.command.front().empty()) error(e.value[0], key + "[0]", "the program name is empty");
}

void Loader::read_env(const Entry& e, const std::string& key, ProcessSpec& p) {
  for (const auto& v : entries(e.value, e.key_node, key, nullptr)) {
    const std::string k = key + "." + v.key;
    bool ok = !v.key.empty() && !std::isdigit(static_cast<unsigned char>(v.key[0]));
    for (char ch : v.key) ok = ok && (std::isalnum(static_cast<unsigned char>(ch)) || ch == '_');
    if (!ok) {
      error(v.key_node, k, "environment variable name `" + v.key + "` may contain only letters, digits and '_' (not first)");
      continue;
    }
    if (!v.value.IsScalar()) {
      error(at(v), k, "expected a string value, got " + kind_of(v.value));
      continue;
    }
    p.env[v.key] = v.value.Scalar();
  }
}

void Loader::read_depends_on(const Entry& e, const std::string& key, ProcessSpec& p) {
  if (!e.value.IsSequence()) {
    error(at(e), key, "expected a list of process names, got " + kind_of(e.value));
    return;
  }
  if (deps_by_index_.size() <= c_index_) deps_by_index_.resize(c_index_ + 1);
  for (size_t i = 0; i < e.value.size(); ++i) {
    const YAML::Node& d = e.value[i];
    const std::string k = key + "[" + std::to_string(i) + "]";
    if (!d.IsScalar()) {
      error(d, k, "expected a process name, got " + kind_of(d));
      continue;
    }
    if (std::find(p.depends_on.begin(), p.depends_on.end(), d.Scalar()) != p.depends_on.end()) {
      error(d, k, "`" + d.Scalar() + "` is listed twice");
      continue;
    }
    p.depends_on.push_back(d.Scalar());
    deps_by_index_[c_index_].emplace_back(d.Scalar(), ref(d, k));
  }
}

void Loader::read_ready(const Entry& e, const std::string& key, ReadySpec& r) {
  static const std::vector<std::string> allowed{"tcp", "topic", "timeout_s"};
  const YAML::Node* tcp = nullptr;
  for (const auto& f : entries(e.value, e.key_node, key, &allowed)) {
    const std::string k = key + "." + f.key;
    if (f.key == "tcp") {
      std::string s;
      if (!get_string(f, k, s)) continue;
      tcp = &f.key_node;
      const size_t colon = s.rfind(':');
      const std::string host = colon == std::string::npos ? "127.0.0.1" : s.substr(0, colon);
      const std::string port = colon == std::string::npos ? s : s.substr(colon + 1);
      char* end = nullptr;
      const long v = std::strtol(port.c_str(), &end, 10);
      in_addr a{};
      if (port.empty() || *end != '\0' || v < 1 || v > 65535) {
        error(at(f), k, "expected PORT or HOST:PORT with a port 1..65535, got `" + s + "`");
      } else if (inet_pton(AF_INET, host.c_str(), &a) != 1) {
        error(at(f), k, "`" + host + "` is not an IPv4 address");
      } else {
        r.tcp_host = host;
        r.tcp_port = static_cast<int>(v);
      }
    } else if (f.key == "topic") {
      if (get_string(f, k, r.topic) && !valid_topic(r.topic)) {
        error(at(f), k, "bad topic name `" + r.topic + "`");
      }
    } else {
      get_double(f, k, 0.0, true, 3600.0, "s", r.timeout_s);
    }
  }
  if (tcp && !r.topic.empty()) error(*tcp, key, "give one readiness check: `tcp` or `topic`, not both");
}

void Loader::check_dependencies(const Composition& c) {
  deps_by_index_.resize(c.processes.size());
  for (size_t i = 0; i < c.processes.size(); ++i) {
    const ProcessSpec& p = c.processes[i];
    for (const auto& [dep, r] : deps_by_index_[i]) {
      const ProcessSpec* q = c.process(dep);
      if (!q) {
        std::vector<std::string> names;
        for (const auto& x : c.processes) names.push_back(x.name);
        error(r, "unknown process `" + dep + "`; processes: " + join(names));
      } else if (q == &p) {
        error(r, "process `" + p.name + "` depends on itself");
      } else if (q->machine != p.machine) {
        error(r, "process `" + p.name + "` (machine `" + p.machine + "`) depends on `" + dep + "` of machine `" +
                     q->machine + "`: dependencies are started by one launcher, so both must be on one machine");
      }
    }
  }
  // Cycles: depth-first, reporting each cycle once at the dependency entry that closes it.
  std::map<std::string, size_t> index;
  for (size_t i = 0; i < c.processes.size(); ++i) index[c.processes[i].name] = i;
  std::vector<int> state(c.processes.size(), 0);   // 0 new, 1 on the path, 2 done
  std::vector<size_t> path;
  std::function<void(size_t)> visit = [&](size_t i) {
    state[i] = 1;
    path.push_back(i);
    for (const auto& [dep, r] : deps_by_index_[i]) {
      auto it = index.find(dep);
      if (it == index.end() || it->second == i) continue;
      const size_t j = it->second;
      if (state[j] == 1) {
        std::string cycle;
        auto from = std::find(path.begin(), path.end(), j);
        for (auto k = from; k != path.end(); ++k) cycle += c.processes[*k].name + " -> ";
        cycle += c.processes[j].name;
        error(r, "dependency cycle: " + cycle + " (depends_on must not loop)");
      } else if (state[j] == 0) {
        visit(j);
      }
    }
    path.pop_back();
    state[i] = 2;
  };
  for (size_t i = 0; i < c.processes.size(); ++i) {
    if (state[i] == 0) visit(i);
  }
}

void Loader::check_topics(const Composition& c, const std::map<std::string, SourceRef>& port_refs) {
  // Where a port's topic is decided: its remap entry, or the component.
  std::map<std::string, SourceRef> comp_refs;
  for (const auto& p : c.processes) {
    for (const auto& ci : p.components) comp_refs[ci.name] = ci.where;
  }
  auto where = [&](const TopicEndpoint& e) {
    auto it = port_refs.find(e.component + "." + e.port);
    return it != port_refs.end() ? it->second : comp_refs[e.component];
  };
  for (const auto& t : composition_topics(c, &reg_)) {
    for (size_t i = 1; i < t.writers.size(); ++i) {
      const auto& w0 = t.writers.front();
      const auto& w = t.writers[i];
      if (w.type_name != w0.type_name) {
        error(where(w), "topic `" + t.topic + "` has writers of different types: " + w.str() + " writes " + w.type_name +
                            " but " + w0.str() + " writes " + w0.type_name);
      }
    }
    for (const auto& r : t.readers) {
      if (t.writers.empty()) {
        if (r.required) {
          error(where(r), "required input " + r.str() + " (" + r.type_name + ") has no writer: nobody in the composition writes topic `" +
                              t.topic + "`");
        } else {
          warn(where(r), "input " + r.str() + ": nobody in the composition writes topic `" + t.topic +
                             "` (it must come from another program)");
        }
        continue;
      }
      const auto& w0 = t.writers.front();
      if (r.type_name != w0.type_name) {
        error(where(r), "topic `" + t.topic + "`: reader " + r.str() + " expects " + r.type_name + " but writer " + w0.str() +
                            " writes " + w0.type_name);
      }
      // QoS: every writer must be able to serve this reader (DDS request/offer rules).
      auto match_qos = [&](const TopicEndpoint& e) {
        auto p = profiles_.endpoints.find(e.qos_profile);
        return !e.qos_profile.empty() && p != profiles_.endpoints.end() ? p->second.qos : qos::from_spec(e.qos);
      };
      const qos::MatchQos rq = match_qos(r);
      for (const auto& w : t.writers) {
        const qos::MatchQos wq = match_qos(w);
        auto q = qos_refs_.find(r.str());
        const SourceRef at_reader = q != qos_refs_.end() ? q->second : where(r);
        for (const auto& why : qos::incompatibilities(wq, rq)) {
          error(at_reader, "topic `" + t.topic + "`: writer " + w.str() + " (" + wq.origin + ") and reader " + r.str() + " (" +
                              rq.origin + ") cannot match: " + why);
        }
      }
    }
  }
}

/// `${NAME}` and `${NAME:-default}` in the text (outside `#` comments) → the environment variable NAME (or
/// the default when it is unset or empty). Lines stay where they are, so messages point into the file as
/// written. `pbd launch` passes its environment to every process, which loads the file the same way.
std::string Loader::expand_variables(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  int line = 1;
  size_t line_start = 0;
  bool comment = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char ch = text[i];
    if (ch == '\n') {
      ++line;
      line_start = i + 1;
      comment = false;
      out += ch;
      continue;
    }
    if (ch == '#' && (i == line_start || text[i - 1] == ' ' || text[i - 1] == '\t')) comment = true;
    if (comment || ch != '$' || i + 1 >= text.size() || text[i + 1] != '{') {
      out += ch;
      continue;
    }
    const size_t close = text.find('}', i + 2);
    const size_t eol = text.find('\n', i);
    SourceRef r;
    r.file = file_;
    r.line = line;
    r.column = static_cast<int>(i - line_start) + 1;
    if (close == std::string::npos || (eol != std::string::npos && close > eol)) {
      error(r, "`${` without a closing `}` on the same line");
      out += ch;
      continue;
    }
    const std::string body = text.substr(i + 2, close - i - 2);
    const size_t dflt = body.find(":-");
    const std::string name = body.substr(0, dflt);
    bool valid = !name.empty() && !std::isdigit(static_cast<unsigned char>(name[0]));
    for (char n : name) valid = valid && (std::isalnum(static_cast<unsigned char>(n)) || n == '_');
    if (!valid) {
      error(r, "`${" + body + "}`: a variable name is letters, digits and `_` (`${NAME}` or `${NAME:-default}`)");
      i = close;
      continue;
    }
    const char* v = std::getenv(name.c_str());
    if (v && *v) {
      const std::string value = v;
      if (value.find('\n') != std::string::npos) error(r, "environment variable `" + name + "` contains a newline");
      out += value;
    } else if (dflt != std::string::npos) {
      out += body.substr(dflt + 2);
    } else {
      error(r, "environment variable `" + name + "` is not set (write `${" + name + ":-default}` to give a default)");
    }
    i = close;
  }
  return out;
}

Composition Loader::run(const std::string& raw_text) {
  Composition c;
  c.file = file_;
  c.text = raw_text;
  const std::string text = raw_text.find("${") == std::string::npos ? raw_text : expand_variables(raw_text);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    SourceRef r;
    r.file = file_;
    r.line = e.mark.line >= 0 ? e.mark.line + 1 : 0;
    r.column = e.mark.column >= 0 ? e.mark.column + 1 : 0;
    error(r, "YAML syntax error: " + e.msg);
    return c;
  }
  if (!root.IsMap()) {
    error(root, "", "a composition is a map with keys name, dds, security, plugins, machines, processes; got " + kind_of(root));
    return c;
  }
  static const std::vector<std::string> allowed{"name", "dds", "security", "plugins", "machines", "processes"};
  const auto top = entries(root, root, "", &allowed);
  std::map<std::string, YAML::Node> later;
  const Entry* processes = nullptr;
  bool have_machines = false;
  // Order matters: plugins before processes (their types), machines before processes.
  for (const auto& e : top) {
    if (e.key == "name") {
      get_string(e, "name", c.name);
    } else if (e.key == "dds") {
      read_dds(e, c, later);
    } else if (e.key == "processes") {
      processes = &e;
    }
  }
  for (const auto& e : top) {
    if (e.key == "plugins") read_plugins(e, c);
    if (e.key == "machines") {
      read_machines(e, c);
      have_machines = true;
    }
  }
  if (!have_machines) {
    MachineSpec m;
    m.name = "localhost";
    m.address = "127.0.0.1";
    m.where = ref(root, "machines");
    c.machines.push_back(m);
  }
  if (c.name.empty()) {
    c.name = fs::path(file_).stem().string();
  }
  if (c.dds.discovery == DiscoveryMode::Server) {
    std::vector<std::string> machine_names;
    for (const auto& m : c.machines) machine_names.push_back(m.name);
    if (c.dds.server_machine.empty()) {
      if (c.machines.size() == 1) {
        c.dds.server_machine = c.machines.front().name;
      } else {
        error(later.count("server") ? later["server"] : root, "dds.server.machine",
              "missing: discovery `server` needs the machine that runs the server; machines: " + join(machine_names));
      }
    } else if (!c.machine(c.dds.server_machine)) {
      error(later["server.machine"], "dds.server.machine",
            "unknown discovery server machine `" + c.dds.server_machine + "`; machines: " + join(machine_names));
    }
  } else if (later.count("server")) {
    warn(ref(later["server"], "dds.server"), "ignored: dds.discovery is not `server`");
  }
  std::map<std::string, SourceRef> component_names;
  std::map<std::string, SourceRef> process_names;
  std::map<std::string, SourceRef> port_refs;
  if (!processes) {
    error(root, "processes", "missing: a composition needs a list of `processes`");
  } else if (!processes->value.IsSequence() || processes->value.size() == 0) {
    error(at(*processes), "processes", "expected a non-empty list of processes, got " + kind_of(processes->value));
  } else {
    for (size_t i = 0; i < processes->value.size(); ++i) {
      c_index_ = c.processes.size();
      read_process(processes->value[i], i, c, component_names, process_names, port_refs);
    }
  }
  check_dependencies(c);
  check_topics(c, port_refs);
  for (const auto& e : top) {
    if (e.key == "security") read_security(e, c);
  }
  check_security(c, root);
  return c;
}

Composition finish(Loader& l, Composition c) {
  auto by_place = [](const Diagnostic& a, const Diagnostic& b) {
    return std::tie(a.where.line, a.where.column) < std::tie(b.where.line, b.where.column);
  };
  std::stable_sort(l.errors.begin(), l.errors.end(), by_place);
  std::stable_sort(l.warnings.begin(), l.warnings.end(), by_place);
  if (!l.errors.empty()) {
    throw CompositionError(l.errors, l.warnings);
  }
  for (const auto& w : l.warnings) {
    c.warnings.push_back(w.str());
  }
  return c;
}

}  // namespace

Composition load_composition_text(const std::string& text, const std::string& name, const LoadOptions& options,
                                  const std::string& base_dir) {
  Registry& reg = options.registry ? *options.registry : Registry::global();
  const std::string file = name.empty() ? std::string("<embedded>") : name;
  Loader l(file, base_dir, reg, options.load_plugins);
  return finish(l, l.run(text));
}

Composition load_composition(const std::string& path, const LoadOptions& options) {
  std::ifstream in(path);
  if (!in) {
    throw ConfigError(path + ": cannot read the composition file");
  }
  std::stringstream ss;
  ss << in.rdbuf();
  Registry& reg = options.registry ? *options.registry : Registry::global();
  Loader l(path, fs::path(path).parent_path().string(), reg, options.load_plugins);
  return finish(l, l.run(ss.str()));
}

}  // namespace pbd
