// pbd — the pbdds command line. `pbd help` lists the subcommands.
#include "command.hpp"

#include <algorithm>
#include <cstring>
#include <exception>
#include <iostream>

namespace pbd::cli {

static std::vector<const Command*>& table() {
  static std::vector<const Command*> t;
  return t;
}

Command::Command(const char* n, const char* s, const char* u, int (*r)(const Args&))
    : name(n), summary(s), usage(u), run(r) {
  table().push_back(this);
}

const std::vector<const Command*>& commands() {
  auto& t = table();
  std::sort(t.begin(), t.end(), [](const Command* a, const Command* b) { return std::strcmp(a->name, b->name) < 0; });
  return t;
}

int usage_error(const Command& c, const std::string& message) {
  std::cerr << "pbd " << c.name << ": " << message << "\nusage:\n" << c.usage << "\n";
  return 2;
}

}  // namespace pbd::cli

namespace {
int help(const std::string& which) {
  for (const auto* c : pbd::cli::commands()) {
    if (which == c->name) {
      std::cout << c->summary << "\nusage:\n" << c->usage << "\n";
      return 0;
    }
  }
  if (!which.empty()) {
    std::cerr << "pbd: unknown command '" << which << "'\n";
  }
  std::cout << "pbd — pbdds command line\nusage: pbd COMMAND [ARGS...]   (pbd help COMMAND for details)\n\ncommands:\n";
  for (const auto* c : pbd::cli::commands()) {
    std::cout << "  " << c->name << std::string(c->name && std::strlen(c->name) < 12 ? 12 - std::strlen(c->name) : 1, ' ')
              << c->summary << "\n";
  }
  return which.empty() ? 0 : 2;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "help") == 0 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    return help(argc >= 3 ? argv[2] : "");
  }
  const std::string name = argv[1];
  pbd::cli::Args args(argv + 2, argv + argc);
  for (const auto* c : pbd::cli::commands()) {
    if (name == c->name) {
      try {
        return c->run(args);
      } catch (const pbd::cli::UsageError& e) {
        return pbd::cli::usage_error(*c, e.what());
      } catch (const std::exception& e) {
        std::cerr << "pbd " << name << ": " << e.what() << "\n";
        return 1;
      }
    }
  }
  return help(name);
}
