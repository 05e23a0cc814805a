// pbd validate FILE — loads and checks a composition (nothing starts); prints OK and a summary, or every error.
#include "common.hpp"

#include <pbd/inspect.hpp>
#include <pbd/security.hpp>

namespace {

int run(const pbd::cli::Args& args);
const pbd::cli::Command cmd{"validate", "check a composition file (every error: file:line:col: key)",
                            "  pbd validate [FILE]      (no FILE: the embedded default composition)", &run};

int run(const pbd::cli::Args& args) {
  std::string file;
  for (const auto& a : args) {
    if (a == "-h" || a == "--help") {
      std::cout << cmd.usage << "\n";
      return 0;
    }
    if (!a.empty() && a[0] == '-') return pbd::cli::usage_error(cmd, "unknown option " + a);
    if (!file.empty()) return pbd::cli::usage_error(cmd, "one FILE only");
    file = a;
  }
  auto c = pbd::cli::fw::load(file);
  if (!c) return 1;
  std::cout << pbd::inspect::composition_summary(*c);
  if (c->security.enabled) {   // the keystore as well: missing/expired certificates, mismatching permissions, modes
    const auto problems = pbd::security::check(*c, "", "");
    for (const auto& p : problems) std::cerr << p.str() << "\n";
    if (!problems.empty()) {
      std::cerr << problems.size() << " DDS-Security problem" << (problems.size() == 1 ? "" : "s") << " in keystore "
                << c->security.keystore << "\n";
      return 1;
    }
    std::cout << "security: keystore " << c->security.keystore << " OK\n";
  }
  return 0;
}

}  // namespace
