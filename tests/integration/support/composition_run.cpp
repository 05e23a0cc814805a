// pbd integration tests — compositions from templates, `pbd launch` children, example_sink reports.
#include "composition_run.hpp"

#include <pbd/examples/example_data.hpp>

#include <yaml-cpp/yaml.h>

#include <sstream>
#include <vector>

namespace pbd::itest {

std::string SinkReport::data_signature() const {
  std::ostringstream s;
  s << "expected_count=" << expected_count << " seed=" << seed << " ok=" << ok << " bad=" << bad << " missing=" << missing
    << " duplicates=" << duplicates << " extra=" << extra << " complete=" << (complete ? "true" : "false") << " digest=" << digest;
  return s.str();
}

SinkReport load_report(const std::string& path) {
  SinkReport r;
  r.text = read_file(path);
  if (r.text.empty()) {
    r.error = "no report at " + path;
    return r;
  }
  try {
    const YAML::Node n = YAML::Load(r.text);
    auto num = [&](const char* k) -> int64_t { return n[k] ? n[k].as<int64_t>() : -1; };
    r.expected_count = num("expected_count");
    r.seed = num("seed");
    r.received = num("received");
    r.ok = num("ok");
    r.bad = num("bad");
    r.missing = num("missing");
    r.duplicates = num("duplicates");
    r.extra = num("extra");
    r.complete = n["complete"] && n["complete"].as<bool>();
    r.first_bad = n["first_bad"] ? n["first_bad"].as<std::string>() : "";
    r.digest = n["digest"] ? n["digest"].as<std::string>() : "";
    r.loaded = true;
  } catch (const std::exception& e) {
    r.error = std::string("report ") + path + " does not parse: " + e.what();
  }
  return r;
}

std::map<std::string, std::string> same_data_vars(int domain, const SameDataParams& p, const std::string& report) {
  std::ostringstream rate;
  rate << p.rate_hz;
  return {{"DOMAIN", std::to_string(domain)},       {"SEED", std::to_string(p.seed)},
          {"COUNT", std::to_string(p.count)},       {"RATE", rate.str()},
          {"PAYLOAD", std::to_string(p.payload_bytes)}, {"REPORT", report},
          {"TOPIC", "itest/" + unique_tag() + "/samples"}};
}

std::string make_composition(const TempDir& dir, const std::string& template_name, const std::string& out_name,
                             const std::map<std::string, std::string>& vars) {
  const std::string src = source_dir() + "/templates/" + template_name;
  const std::string text = read_file(src);
  if (text.empty()) throw std::runtime_error("template not found: " + src);
  const std::string out = dir / out_name;
  write_file(out, render(text, vars));
  return out;
}

Child launch(const std::string& file, const std::string& machine, const std::string& log, const std::string& netns) {
  std::vector<std::string> argv = {pbd_cli(), "launch", file};
  if (!machine.empty()) {
    argv.push_back("--machine");
    argv.push_back(machine);
  }
  if (!netns.empty()) argv = NetnsPair::exec_in(netns, argv);
  return Child(argv, log);
}

SinkReport wait_complete(const std::string& report, std::chrono::milliseconds timeout) {
  SinkReport r;
  poll_until(timeout, [&] {
    r = load_report(report);
    return r.loaded && r.complete;
  }, 100ms);
  return r;
}

std::string expected_signature(const SameDataParams& p) {
  SinkReport r;
  r.expected_count = p.count;
  r.seed = p.seed;
  r.ok = p.count;
  r.bad = 0;
  r.missing = 0;
  r.duplicates = 0;
  r.extra = 0;
  r.complete = true;
  r.digest = pbd::examples::digest_hex(pbd::examples::expected_example_digest(
      static_cast<uint64_t>(p.seed), static_cast<uint64_t>(p.count), static_cast<size_t>(p.payload_bytes)));
  return r.data_signature();
}

std::string logged_source_digest(const std::string& log) {
  const std::string key = "samples, digest ";
  const size_t sent = log.find("sent all ");
  if (sent == std::string::npos) return "";
  const size_t at = log.find(key, sent);
  if (at == std::string::npos) return "";
  return log.substr(at + key.size(), 18);
}

std::string tail(const std::string& text, size_t lines) {
  size_t pos = text.size();
  for (size_t n = 0; n <= lines && pos != std::string::npos && pos > 0; ++n) pos = text.rfind('\n', pos - 1);
  return pos == std::string::npos || pos == 0 ? text : text.substr(pos + 1);
}

}  // namespace pbd::itest
