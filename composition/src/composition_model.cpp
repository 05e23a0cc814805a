// pbd — the composition model: small accessors of composition.hpp.
#include <pbd/composition.hpp>

#include <algorithm>
#include <functional>
#include <map>

namespace pbd {

std::string SourceRef::str() const {
  std::string s = file.empty() ? std::string("<composition>") : file;
  if (line > 0) {
    s += ":" + std::to_string(line);
    if (column > 0) {
      s += ":" + std::to_string(column);
    }
  }
  if (!key.empty()) {
    s += ": key `" + key + "`";
  }
  return s;
}

const char* to_string(RestartPolicy::When w) {
  switch (w) {
    case RestartPolicy::When::Never: return "never";
    case RestartPolicy::When::OnFailure: return "on-failure";
    case RestartPolicy::When::Always: return "always";
  }
  return "?";
}

const char* to_string(ErrorPolicy p) {
  switch (p) {
    case ErrorPolicy::Recover: return "recover";
    case ErrorPolicy::Exit: return "exit";
    case ErrorPolicy::Stay: return "stay";
  }
  return "?";
}

const char* to_string(DiscoveryMode m) {
  switch (m) {
    case DiscoveryMode::Multicast: return "multicast";
    case DiscoveryMode::Unicast: return "unicast";
    case DiscoveryMode::Server: return "server";
  }
  return "?";
}

std::string ComponentInstance::topic_of(const PortInfo& port) const {
  auto it = remaps.find(port.name);
  if (it != remaps.end()) {
    return it->second;
  }
  it = remaps.find(port.topic);
  if (it != remaps.end()) {
    return it->second;
  }
  return port.topic;
}

const MachineSpec* Composition::machine(const std::string& n) const {
  for (const auto& m : machines) {
    if (m.name == n) {
      return &m;
    }
  }
  return nullptr;
}

const ProcessSpec* Composition::process(const std::string& n) const {
  for (const auto& p : processes) {
    if (p.name == n) {
      return &p;
    }
  }
  return nullptr;
}

}  // namespace pbd

namespace pbd {

std::vector<const ProcessSpec*> start_order(const Composition& c, const std::vector<const ProcessSpec*>& subset) {
  // Depth-first over depends_on in file order; a dependency outside `subset` is someone else's to start.
  std::vector<const ProcessSpec*> out;
  std::map<std::string, int> mark;   // 1: in progress, 2: placed
  std::function<void(const ProcessSpec*)> visit = [&](const ProcessSpec* p) {
    int& m = mark[p->name];
    if (m != 0) return;   // placed, or a cycle (validation reports it)
    m = 1;
    for (const auto& d : p->depends_on) {
      const ProcessSpec* q = c.process(d);
      if (q && std::find(subset.begin(), subset.end(), q) != subset.end()) visit(q);
    }
    mark[p->name] = 2;
    out.push_back(p);
  };
  for (const ProcessSpec* p : subset) visit(p);
  return out;
}

}  // namespace pbd
