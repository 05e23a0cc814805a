// pbd validate FILE — loads and checks a composition (nothing starts); prints OK and a summary, or every error.
#include "common.hpp"

#include <pbd/inspect.hpp>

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
  return 0;
}

}  // namespace
