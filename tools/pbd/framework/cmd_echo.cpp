// pbd echo TOPIC — prints the samples of a topic as text without compiled types: the type name comes from
// discovery, the bytes are decoded from the IDL text of the contract (pbd::idl::idl_text + pbd::idl_introspect).
#include "common.hpp"

#include <pbd/idl/idl_text.hpp>

#include <pbd/idl/introspect.hpp>

#include <atomic>
#include <csignal>
#include <map>
#include <memory>

namespace {

std::atomic<bool> g_stop{false};
void on_stop(int) { g_stop = true; }

int run(const pbd::cli::Args& args);
const pbd::cli::Command cmd{"echo", "print the samples of a topic as readable text (any type of the IDL contract)",
                            "  pbd echo TOPIC [--count N] [--wait S] [--hex] [--domain N | --composition FILE [--machine M] [--identity ID]]\n"
                            "    --count N  stop after N samples (default: until Ctrl-C)\n"
                            "    --wait S   fail when no writer / no sample comes for S seconds (default: wait forever)\n"
                            "    --hex      also print the raw CDR bytes",
                            &run};

/// Decodes with the IDL text of the contract; one parsed library per type.
std::string decode(const std::string& type, const std::vector<uint8_t>& bytes) {
  static std::map<std::string, std::unique_ptr<pbd::idl::TypeLibrary>> libs;
  auto& lib = libs[type];
  if (!lib) {
    const char* text = pbd::idl::idl_text(type);
    if (!text) throw std::runtime_error("type `" + type + "` is not in this build's IDL contract");
    lib = std::make_unique<pbd::idl::TypeLibrary>();
    lib->parse_string(text, type);
  }
  pbd::idl::TextOptions t;
  return pbd::idl::decode_to_text(lib->at(type), bytes.data(), bytes.size(), t);
}

int run(const pbd::cli::Args& all) {
  pbd::inspect::Target target;
  pbd::cli::Args args;
  int rc = 0;
  if (!pbd::cli::fw::target_options(cmd, all, target, args, rc)) return rc;
  pbd::inspect::EchoOptions o;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--count") {
      auto v = pbd::cli::fw::value(cmd, args, i, rc);
      if (!v) return rc;
      char* end = nullptr;
      o.count = std::strtoll(v->c_str(), &end, 10);
      if (v->empty() || *end != '\0' || o.count <= 0) return pbd::cli::usage_error(cmd, "--count needs an integer > 0, got " + *v);
    } else if (a == "--wait") {
      auto v = pbd::cli::fw::value(cmd, args, i, rc);
      if (!v || !pbd::cli::fw::seconds(cmd, "--wait", *v, o.wait_s, rc)) return rc;
    } else if (a == "--hex") {
      o.hex = true;
    } else if (!a.empty() && a[0] == '-') {
      return pbd::cli::usage_error(cmd, "unknown option " + a);
    } else if (o.topic.empty()) {
      o.topic = a;
    } else {
      return pbd::cli::usage_error(cmd, "one TOPIC only");
    }
  }
  if (o.topic.empty()) return pbd::cli::usage_error(cmd, "TOPIC is required");
  o.decoder = &decode;
  std::signal(SIGINT, on_stop);
  std::signal(SIGTERM, on_stop);
  return pbd::inspect::echo(target, o, std::cout, g_stop);
}

}  // namespace
