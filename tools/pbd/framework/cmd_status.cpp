// pbd status — the heartbeat of every component on the domain (pbd::msg::ComponentHeartbeat on system/heartbeat;
// pbd::msg::ComponentStatus on system/status from older builds).
#include "common.hpp"

namespace {

int run(const pbd::cli::Args& args);
const pbd::cli::Command cmd{"status", "show every component's heartbeat: machine, process, pid, state, reason, age",
                            "  pbd status [--domain N | --composition FILE [--machine M] [--identity ID]] [--wait S]\n"
                            "    --wait S   listen this long (default 2 s)",
                            &run};

int run(const pbd::cli::Args& all) {
  pbd::inspect::Target target;
  pbd::cli::Args args;
  int rc = 0;
  if (!pbd::cli::fw::target_options(cmd, all, target, args, rc)) return rc;
  double wait = 2.0;
  if (!pbd::cli::fw::wait_only(cmd, args, wait, rc)) return rc;
  const auto rows = pbd::inspect::collect_status(target, wait);
  std::cout << "# " << rows.size() << " component" << (rows.size() == 1 ? "" : "s") << " on " << target.describe() << "\n"
            << pbd::inspect::status_table(rows);
  return 0;
}

}  // namespace
