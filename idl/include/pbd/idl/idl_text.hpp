// pbd::idl — the IDL text of every topic type, embedded in libpbd_idl at build time.
// The recorder stores it as the MCAP `omgidl` schema of a channel, so a recording can be decoded later
// (with pbd::idl_introspect) without the compiled types of the build that wrote it.
#pragma once

#include <string>
#include <vector>

namespace pbd::idl {

/// One topic type of the contract.
struct TypeEntry {
  const char* type_name;      ///< fully qualified IDL name, "pbd::msg::RobotState"
  const char* idl_file;       ///< IDL file that defines it, "Robot.idl" (relative to idl/)
  bool keyed;                 ///< the type has @key members
  unsigned short schema_version;  ///< the <Type>_SCHEMA_VERSION constant of this build
  const char* idl_text;       ///< self-contained IDL text (see idl_text())
};

/// Self-contained IDL text for `type_name` ("pbd::msg::RobotState" or "pbd/msg/RobotState"): the
/// defining file with every file it includes inlined before it (each once), preprocessor lines removed.
/// Returns nullptr for an unknown type.
const char* idl_text(const std::string& type_name);

/// All topic types of the contract, sorted by type name.
const std::vector<TypeEntry>& types();

/// All topic type names ("pbd::msg::X"), sorted.
std::vector<std::string> type_names();

/// The entry for `type_name`, or nullptr.
const TypeEntry* find_type(const std::string& type_name);

}  // namespace pbd::idl
