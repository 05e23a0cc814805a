// The `pbd` command line: one program, one file per subcommand (tools/pbd/cmd_<name>.cpp), each a thin
// shell over a library (composition, seds, ...). A subcommand registers itself:
//   static pbd::cli::Command reg{"train", "train a SEDS model from demonstrations", "pbd train DEMOS -o MODEL [...]", &run_train};
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace pbd::cli {

using Args = std::vector<std::string>;

/// A bad argument: thrown by a subcommand, printed by `pbd` with the subcommand's usage (exit code 2).
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};   ///< the arguments after the subcommand name

struct Command {
  const char* name;
  const char* summary;   ///< one line for `pbd help`
  const char* usage;     ///< usage lines for `pbd help NAME` and for argument errors
  int (*run)(const Args& args);   ///< exit code: 0 ok, 1 failure, 2 usage error
  Command(const char* n, const char* s, const char* u, int (*r)(const Args&));
};

const std::vector<const Command*>& commands();

/// Prints "pbd NAME: message" and the usage to stderr; returns 2 (the usage-error exit code).
int usage_error(const Command& c, const std::string& message);

}  // namespace pbd::cli
