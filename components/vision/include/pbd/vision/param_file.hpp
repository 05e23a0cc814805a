// pbd::vision — writing a component's parameters into a composition file in place (no DDS).
//
// `pbd calibrate camera` stores the calibrated extrinsic and residual in the composition's parameters of the
// safety monitor (or any named component). The file is edited as text so that its comments, order and
// `${NAME:-default}` references stay as they are: the component (found by its `name:`, or by its `type:`
// when no component has that name) gets each key's value replaced where the key exists, or added to its
// `params:` (flow `{ ... }` or block style), or a `params: { ... }` line added when it has none. The result is
// parsed again and every written value read back before it is returned.
#pragma once

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace pbd::vision {

/// The file cannot be updated safely (no such component, a multi-line value, ...). The message names the file
/// (`label`), the line and the key.
struct ParamFileError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Returns `yaml` with the component's parameters set: values are YAML text ("[0.1, 0.2]", "0.004").
std::string set_component_params(const std::string& yaml, const std::string& component,
                                 const std::vector<std::pair<std::string, std::string>>& values,
                                 const std::string& label = "composition");

/// Reads the file, sets the parameters and writes it back atomically (temporary file + rename). Throws
/// ParamFileError naming the file.
void update_param_file(const std::string& path, const std::string& component,
                       const std::vector<std::pair<std::string, std::string>>& values);

}  // namespace pbd::vision
