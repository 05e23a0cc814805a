// Shared helpers of the framework subcommands (argument parsing, composition loading).
#pragma once

#include "../command.hpp"

#include <pbd/composition_loader.hpp>

#include <cstdlib>
#include <iostream>
#include <optional>
#include <string>

namespace pbd::cli::fw {

/// Value of option `name` at args[i + 1] (advances i); nullopt (and a usage error printed) when missing.
inline std::optional<std::string> value(const Command& c, const Args& args, size_t& i, int& rc) {
  if (i + 1 >= args.size()) {
    rc = usage_error(c, args[i] + " needs a value");
    return std::nullopt;
  }
  return args[++i];
}

/// Parses a number; false when it is not one.
inline bool to_double(const std::string& s, double& out) {
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return !s.empty() && *end == '\0';
}

/// Loads FILE, or the embedded default when FILE is empty. Errors (every one) are printed; nullopt then.
inline std::optional<Composition> load(const std::string& file, std::ostream& err = std::cerr) {
  try {
    if (file.empty()) {
      Composition c = load_composition_text(default_composition_text(),
                                            std::string("<embedded:") + default_composition_name() + ">");
      c.embedded = true;
      return c;
    }
    return load_composition(file);
  } catch (const CompositionError& e) {
    for (const auto& d : e.errors()) err << d.str() << "\n";
    for (const auto& d : e.warnings()) err << d.str() << "\n";
    err << e.errors().size() << " error" << (e.errors().size() == 1 ? "" : "s") << " in "
        << (file.empty() ? std::string("the embedded composition") : file) << "\n";
  } catch (const ConfigError& e) {
    err << e.what() << "\n";
  }
  return std::nullopt;
}

}  // namespace pbd::cli::fw

#include <pbd/inspect.hpp>
#include <pbd/security.hpp>

namespace pbd::cli::fw {

/// Parses the shared `--domain N | --composition FILE [--machine M]` options of the inspection commands
/// (consumes them from args; the rest is returned in `rest`). Returns false after printing a usage error.
inline bool target_options(const Command& c, const Args& args, inspect::Target& target, Args& rest, int& rc) {
  std::string file, machine, identity;
  if (const char* env = std::getenv("PBD_IDENTITY")) identity = env;
  int domain = -1;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--identity") {
      auto v = value(c, args, i, rc);
      if (!v) return false;
      identity = *v;
    } else if (a == "--domain" || a == "--composition" || a == "--machine") {
      auto v = value(c, args, i, rc);
      if (!v) return false;
      if (a == "--domain") {
        char* end = nullptr;
        const long d = std::strtol(v->c_str(), &end, 10);
        if (v->empty() || *end != '\0' || d < 0 || d > 232) {
          rc = usage_error(c, "--domain needs an integer in 0..232, got " + *v);
          return false;
        }
        domain = static_cast<int>(d);
      } else {
        (a == "--composition" ? file : machine) = *v;
      }
    } else {
      rest.push_back(a);
    }
  }
  if (!file.empty() && domain >= 0) {
    rc = usage_error(c, "give --domain or --composition, not both");
    return false;
  }
  if (!file.empty()) {
    auto comp = load(file);
    if (!comp) {
      rc = 1;
      return false;
    }
    target.composition = *comp;
    if (!machine.empty() && !comp->machine(machine)) {
      rc = usage_error(c, "unknown machine `" + machine + "` in " + file);
      return false;
    }
    target.machine = machine.empty() && !comp->machines.empty() ? comp->machines.front().name : machine;
    // DDS-Security: the tool's identity (--identity or $PBD_IDENTITY); without one it joins without
    // security and sees nothing protected: say so.
    if (comp->security.enabled) {
      if (identity.empty()) {
        std::string known;
        for (const auto& id : security::plan(*comp)) known += (known.empty() ? "" : ", ") + id.name;
        std::cerr << "pbd " << c.name << ": composition `" << comp->name << "` has DDS-Security on (" << file
                  << ") and this tool has no identity (--identity NAME or PBD_IDENTITY; identities: " << known
                  << "): it joins without one, and the lab's participants refuse it: no protected topic is seen\n";
      } else {
        target.composition.security.identity = identity;
      }
    }
  } else {
    target = inspect::domain_target(domain < 0 ? 0 : domain);
  }
  return true;
}

/// Parses seconds > 0 for option `name`.
inline bool seconds(const Command& c, const std::string& name, const std::string& v, double& out, int& rc) {
  if (!to_double(v, out) || out <= 0) {
    rc = usage_error(c, name + " needs seconds > 0, got " + v);
    return false;
  }
  return true;
}

/// Parses the arguments of a listening inspection command (topics, status): `[--wait S]` only.
inline bool wait_only(const Command& c, const Args& args, double& wait, int& rc) {
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--wait") {
      auto v = value(c, args, i, rc);
      if (!v || !seconds(c, "--wait", *v, wait, rc)) return false;
    } else {
      rc = usage_error(c, "unknown argument " + args[i]);
      return false;
    }
  }
  return true;
}

}  // namespace pbd::cli::fw

#include <pbd/runtime.hpp>

#include <atomic>
#include <csignal>

namespace pbd::cli::fw {

/// A composition of one process `pbd_cli` holding `component`, on the target's domain and machines (the live
/// commands: pbd run / teach / train --watch host their one component this way).
inline pbd::Composition cli_composition(const inspect::Target& target, const pbd::ComponentInstance& component) {
  pbd::Composition c;
  c.name = "pbd-cli";
  c.dds = target.composition.dds;
  c.machines = target.composition.machines;
  pbd::ProcessSpec p;
  p.name = "pbd_cli";
  p.machine = target.machine.empty() ? (c.machines.empty() ? std::string() : c.machines.front().name) : target.machine;
  if (c.machines.empty()) {
    pbd::MachineSpec m;
    m.name = "local";
    m.address = "127.0.0.1";
    c.machines.push_back(m);
    p.machine = "local";
  }
  p.components = {component};
  c.processes = {p};
  return c;
}

/// SIGINT / SIGTERM / SIGHUP set a flag (the previous handlers are restored on destruction): a live command polls
/// `interrupted()` and leaves through its normal path, so every exit restores what it changed (the terminal too).
class InterruptFlag {
public:
  InterruptFlag() {
    flag() = 0;
    struct sigaction sa {};
    sa.sa_handler = [](int sig) { flag() = sig; };
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
    sigaction(SIGHUP, &sa, &old_hup_);
  }
  ~InterruptFlag() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
    sigaction(SIGHUP, &old_hup_, nullptr);
  }
  InterruptFlag(const InterruptFlag&) = delete;
  InterruptFlag& operator=(const InterruptFlag&) = delete;
  /// The signal received (0: none).
  int signal() const { return flag(); }
  bool interrupted() const { return flag() != 0; }

private:
  static volatile std::sig_atomic_t& flag() {
    static volatile std::sig_atomic_t f = 0;
    return f;
  }
  struct sigaction old_int_ {}, old_term_ {}, old_hup_ {};
};

}  // namespace pbd::cli::fw
