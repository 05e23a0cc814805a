// pbd components — every registered component type with its parameters and topics (from ComponentSpec).
#include "common.hpp"

#include <pbd/inspect.hpp>

#include <fstream>
#include <sstream>

namespace {

int run(const pbd::cli::Args& args);
const pbd::cli::Command cmd{
    "components", "list the component types: parameters (default, unit, bounds) and topics (type, QoS)",
    "  pbd components [--plugin FILE]... [--markdown [-o FILE] | --check FILE]\n"
    "    --markdown     Markdown (docs/components.md is generated with it)\n"
    "    -o FILE        write to FILE instead of stdout\n"
    "    --check FILE   exit 1 when FILE differs from the generated Markdown",
    &run};

int run(const pbd::cli::Args& args) {
  bool markdown = false;
  std::string out_file, check_file;
  int rc = 0;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--markdown") {
      markdown = true;
    } else if (a == "-o") {
      auto v = pbd::cli::fw::value(cmd, args, i, rc);
      if (!v) return rc;
      out_file = *v;
    } else if (a == "--check") {
      auto v = pbd::cli::fw::value(cmd, args, i, rc);
      if (!v) return rc;
      check_file = *v;
    } else if (a == "--plugin") {
      auto v = pbd::cli::fw::value(cmd, args, i, rc);
      if (!v) return rc;
      pbd::Registry::global().load_plugin(*v);
    } else {
      return pbd::cli::usage_error(cmd, "unknown argument " + a);
    }
  }
  for (const auto& e : pbd::Registry::global().registration_errors()) std::cerr << "pbd components: " << e << "\n";
  const std::string text = (markdown || !check_file.empty()) ? pbd::inspect::components_markdown(pbd::Registry::global())
                                                             : pbd::inspect::components_text(pbd::Registry::global());
  if (!check_file.empty()) {
    std::ifstream in(check_file);
    std::stringstream ss;
    ss << in.rdbuf();
    if (ss.str() != text) {
      std::cerr << "pbd components: " << check_file
                << " is out of date: regenerate it with `pbd components --markdown -o " << check_file << "`\n";
      return 1;
    }
    std::cout << check_file << " is up to date\n";
    return 0;
  }
  if (!out_file.empty()) {
    std::ofstream o(out_file);
    if (!(o << text)) {
      std::cerr << "pbd components: cannot write " << out_file << "\n";
      return 1;
    }
    return 0;
  }
  std::cout << text;
  return 0;
}

}  // namespace
