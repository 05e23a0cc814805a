// pbd train --watch: the live view of a trainer over DDS (tools/pbd/framework/cmd_train_watch.cpp). `pbd train`
// (learn/cmd_train.cpp) hands its arguments over when they contain --watch.
#pragma once

#include "../command.hpp"

namespace pbd::cli::fw {

/// Usage lines of `pbd train --watch` (part of `pbd help train`).
extern const char* const train_watch_usage;
/// Runs `pbd train --watch ...`; the exit code (0 done and the model published, 1 no trainer / failed / cancelled,
/// 2 usage, 130 interrupted).
int train_watch(const Command& train_command, const Args& args);

}  // namespace pbd::cli::fw
