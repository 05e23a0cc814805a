// pbd topics — the topics seen on a DDS domain: type names, writer and reader counts (from discovery).
#include "common.hpp"

#include <iomanip>

namespace {

int run(const pbd::cli::Args& args);
const pbd::cli::Command cmd{"topics", "list the topics on a DDS domain with types and writer/reader counts",
                            "  pbd topics [--domain N | --composition FILE [--machine M] [--identity ID]] [--wait S]\n"
                            "    --wait S   listen to discovery this long (default 2 s)",
                            &run};

int run(const pbd::cli::Args& all) {
  pbd::inspect::Target target;
  pbd::cli::Args args;
  int rc = 0;
  if (!pbd::cli::fw::target_options(cmd, all, target, args, rc)) return rc;
  double wait = 2.0;
  if (!pbd::cli::fw::wait_only(cmd, args, wait, rc)) return rc;
  const auto topics = pbd::inspect::discover_topics(target, wait);
  std::cout << "# " << topics.size() << " topic" << (topics.size() == 1 ? "" : "s") << " on " << target.describe()
            << " (listened " << wait << " s)\n";
  if (topics.empty()) return 0;
  size_t w = 5;
  for (const auto& t : topics) w = std::max(w, t.name.size());
  std::cout << std::left << std::setw(static_cast<int>(w + 2)) << "TOPIC" << std::setw(36) << "TYPE" << std::setw(9)
            << "WRITERS" << "READERS\n";
  for (const auto& t : topics) {
    std::string types;
    for (const auto& ty : t.types) types += (types.empty() ? "" : " | ") + ty;
    if (t.types.size() > 1) types += "  (CONFLICT)";
    std::cout << std::setw(static_cast<int>(w + 2)) << t.name << std::setw(36) << (types + (t.keyed ? " (keyed)" : ""))
              << std::setw(9) << t.writers << t.readers << "\n";
  }
  return 0;
}

}  // namespace
