// pbd — loading and validating a composition file (schema: config/compositions/README.md).
// The whole file is checked before anything starts, and every problem is reported, not just the first:
//   demo.yaml:12:17: key `processes[0].components[1].params.rate_hz`: value 0 is below the minimum 1 [Hz]
// Errors throw one CompositionError (a ConfigError) carrying the whole list; warnings are returned in
// Composition::warnings.
#pragma once

#include <pbd/component.hpp>
#include <pbd/composition.hpp>

#include <string>
#include <vector>

namespace pbd {

/// One problem found in a composition.
struct Diagnostic {
  enum class Severity { Error, Warning };
  Severity severity = Severity::Error;  ///< errors refuse the composition, warnings do not
  SourceRef where;                      ///< file, line, column and key of the offending input
  std::string message;                  ///< what is wrong, naming value, limit and alternatives
  /// "FILE:LINE:COL: key `KEY`: message" (warnings: "...: warning: message").
  std::string str() const;
};

/// Thrown by the loaders when a composition has at least one error. what() is every error, one per line.
class CompositionError : public ConfigError {
public:
  CompositionError(std::vector<Diagnostic> errors, std::vector<Diagnostic> warnings);
  const std::vector<Diagnostic>& errors() const { return errors_; }      ///< every error, in file order
  const std::vector<Diagnostic>& warnings() const { return warnings_; }  ///< warnings found as well

private:
  std::vector<Diagnostic> errors_;
  std::vector<Diagnostic> warnings_;
};

/// How a composition is loaded.
struct LoadOptions {
  Registry* registry = nullptr;   ///< component types to check against (nullptr: Registry::global())
  bool load_plugins = true;       ///< dlopen() the `plugins:` files into the registry (false: only check they exist)
};

/// Loads, resolves and validates a composition file. Throws CompositionError (every problem) or
/// ConfigError (the file cannot be read).
Composition load_composition(const std::string& path, const LoadOptions& options = {});

/// Same for YAML text; `name` is used as the file name in messages ("<embedded:NAME>"), relative
/// plugin/QoS paths are resolved against `base_dir` (empty: the current directory).
Composition load_composition_text(const std::string& text, const std::string& name,
                                  const LoadOptions& options = {}, const std::string& base_dir = "");

/// The embedded default composition (config/compositions/demo.yaml compiled into the binary).
const char* default_composition_text();
/// Name used for it in messages and on the command line ("demo").
const char* default_composition_name();

/// One end of a topic: a port of a component instance.
struct TopicEndpoint {
  std::string process;     ///< process name
  std::string component;   ///< component instance name
  std::string port;        ///< port name
  std::string type_name;   ///< IDL type of the port
  bool required = false;   ///< a Read port that must have a writer
  QosSpec qos;             ///< the port's declared QoS
  std::string qos_profile; ///< the XML profile that replaces it (`qos: { PORT: PROFILE }`), or empty
  std::string str() const { return component + "." + port; }   ///< "source.out"
};

/// A topic of a composition after remapping, with its writers and readers.
struct TopicUse {
  std::string topic;                     ///< topic name after remapping
  std::string type_name;                 ///< the writers' type (the readers' if nobody writes)
  std::vector<TopicEndpoint> writers;    ///< ports writing it
  std::vector<TopicEndpoint> readers;    ///< ports reading it
};

/// The topics of a validated composition, sorted by name (types looked up in `registry`, nullptr: global).
std::vector<TopicUse> composition_topics(const Composition& c, const Registry* registry = nullptr);

/// The processes that run on `machine` (all of them when `machine` is empty), in file order.
std::vector<const ProcessSpec*> processes_on(const Composition& c, const std::string& machine);

}  // namespace pbd
