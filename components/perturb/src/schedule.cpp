// pbd::perturb — reading and checking a perturbation schedule (yaml-cpp; marks give the lines).
#include "pbd/perturb/schedule.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace pbd::perturb {

const char* to_string(Kind k) {
  switch (k) {
    case Kind::Push: return "push";
    case Kind::Force: return "force";
    case Kind::TargetJump: return "target_jump";
    case Kind::Delay: return "delay";
    case Kind::Jitter: return "jitter";
    case Kind::Drop: return "drop";
    case Kind::Stall: return "stall";
    case Kind::Person: return "person";
  }
  return "?";
}

bool is_temporal(Kind k) { return k == Kind::Delay || k == Kind::Jitter || k == Kind::Drop || k == Kind::Stall; }

const char* to_string(Expect e) { return e == Expect::RideThrough ? "ride_through" : "stop_until_started"; }

std::vector<const Event*> Schedule::for_execution(uint32_t n) const {
  std::vector<const Event*> out;
  for (const Event& e : events)
    if (!e.execution || *e.execution == n) out.push_back(&e);
  return out;
}

std::vector<std::string> Schedule::topics() const {
  std::set<std::string> s;
  for (const Event& e : events)
    if (is_temporal(e.kind)) s.insert(e.topic);
  return {s.begin(), s.end()};
}

namespace {

class Reader {
public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const YAML::Node& n, const std::string& key, const std::string& msg) const {
    std::ostringstream o;
    o << file_;
    if (n.IsDefined() && n.Mark().line >= 0) o << ":" << n.Mark().line + 1;
    o << ": " << (key.empty() ? std::string() : key + ": ") << msg;
    throw ScheduleError(o.str());
  }

  double number(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(n, key, "expected a number");
    try {
      const double v = n.as<double>();
      if (!std::isfinite(v)) fail(n, key, "expected a finite number, got " + n.Scalar());
      return v;
    } catch (const YAML::Exception&) {
      fail(n, key, "expected a number, got '" + n.Scalar() + "'");
    }
  }
  double number_in(const YAML::Node& n, const std::string& key, double lo, double hi, bool lo_open) const {
    const double v = number(n, key);
    if (v < lo || v > hi || (lo_open && v == lo)) {
      std::ostringstream o;
      o << "value " << v << " is outside " << (lo_open ? "(" : "[") << lo << ", " << hi << "]";
      fail(n, key, o.str());
    }
    return v;
  }
  std::string text(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar() || n.Scalar().empty()) fail(n, key, "expected a non-empty string");
    return n.Scalar();
  }
  Vec3 vec3(const YAML::Node& n, const std::string& key, double limit) const {
    if (!n.IsSequence() || n.size() != 3) fail(n, key, "expected 3 values [x, y, z]");
    Vec3 v{};
    for (size_t i = 0; i < 3; ++i) v[i] = number_in(n[i], key + "[" + std::to_string(i) + "]", -limit, limit, false);
    return v;
  }

  Schedule read(const std::string& text) {
    YAML::Node root;
    try {
      root = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      std::ostringstream o;
      o << file_ << ":" << e.mark.line + 1 << ": YAML: " << e.msg;
      throw ScheduleError(o.str());
    }
    Schedule s;
    s.file = file_;
    if (!root.IsMap()) fail(root, "", "a schedule is a map with `events` (and optionally `name`)");
    for (const auto& kv : root) {
      const std::string k = kv.first.Scalar();
      if (k == "name") {
        s.name = this->text(kv.second, "name");
      } else if (k != "events") {
        fail(kv.first, k, "unknown key (known: name, events)");
      }
    }
    const YAML::Node events = root["events"];
    if (!events || !events.IsSequence() || events.size() == 0) fail(root, "events", "a non-empty list of perturbations is required");
    std::set<std::string> names;
    for (size_t i = 0; i < events.size(); ++i) {
      Event e = event(events[i], "events[" + std::to_string(i) + "]");
      if (!names.insert(e.name).second) fail(events[i], "events[" + std::to_string(i) + "].name", "duplicate name '" + e.name + "'");
      s.events.push_back(std::move(e));
    }
    return s;
  }

  Event event(const YAML::Node& n, const std::string& where) const {
    if (!n.IsMap()) fail(n, where, "expected a map (name, kind, at, ...)");
    Event e;
    e.line = n.Mark().line >= 0 ? n.Mark().line + 1 : 0;
    const YAML::Node kind = n["kind"];
    if (!kind) fail(n, where + ".kind", "required (push, force, target_jump, delay, jitter, drop, stall, person)");
    const std::string k = text(kind, where + ".kind");
    static const std::vector<std::pair<std::string, Kind>> kinds = {
        {"push", Kind::Push}, {"force", Kind::Force}, {"target_jump", Kind::TargetJump}, {"delay", Kind::Delay},
        {"jitter", Kind::Jitter}, {"drop", Kind::Drop}, {"stall", Kind::Stall}, {"person", Kind::Person}};
    auto it = std::find_if(kinds.begin(), kinds.end(), [&](const auto& p) { return p.first == k; });
    if (it == kinds.end()) fail(kind, where + ".kind", "unknown kind '" + k + "' (known: push, force, target_jump, delay, jitter, drop, stall, person)");
    e.kind = it->second;

    // the fields each kind takes, besides the common ones
    std::set<std::string> allowed = {"name", "kind", "execution", "at", "expect", "max_deviation_m", "restart_after_s"};
    switch (e.kind) {
      case Kind::Push: allowed.insert("displacement"); break;
      case Kind::Force: allowed.insert({"velocity", "duration_s"}); break;
      case Kind::TargetJump: allowed.insert("offset"); break;
      case Kind::Delay: allowed.insert({"topic", "delay_s", "duration_s"}); break;
      case Kind::Jitter: allowed.insert({"topic", "delay_s", "jitter_s", "duration_s", "seed"}); break;
      case Kind::Drop: allowed.insert({"topic", "probability", "duration_s", "seed"}); break;
      case Kind::Stall: allowed.insert({"topic", "duration_s"}); break;
      case Kind::Person: allowed.insert("duration_s"); break;
    }
    for (const auto& kv : n) {
      const std::string key = kv.first.Scalar();
      if (!allowed.count(key)) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(kv.first, where + "." + key, std::string("not a field of kind ") + to_string(e.kind) + " (its fields: " + list + ")");
      }
    }
    auto need = [&](const char* key) -> YAML::Node {
      const YAML::Node v = n[key];
      if (!v) fail(n, where + "." + key, std::string("required for kind ") + to_string(e.kind));
      return v;
    };
    e.name = n["name"] ? text(n["name"], where + ".name") : where;
    if (n["execution"]) e.execution = static_cast<uint32_t>(number_in(n["execution"], where + ".execution", 0, 1e6, false));
    if (e.execution && static_cast<double>(*e.execution) != n["execution"].as<double>())
      fail(n["execution"], where + ".execution", "expected a whole number");

    const YAML::Node at = need("at");
    if (!at.IsMap() || at.size() != 1) fail(at, where + ".at", "expected { time_s: S } or { progress: P }");
    if (at["time_s"]) {
      e.at_time_s = number_in(at["time_s"], where + ".at.time_s", 0, 3600, false);
    } else if (at["progress"]) {
      e.at_progress = number_in(at["progress"], where + ".at.progress", 0, 1, false);
      if (*e.at_progress >= 1) fail(at["progress"], where + ".at.progress", "must be below 1 (1 is the target)");
    } else {
      fail(at, where + ".at", "expected { time_s: S } or { progress: P }");
    }

    switch (e.kind) {
      case Kind::Push: e.displacement = vec3(need("displacement"), where + ".displacement", 0.2); break;
      case Kind::Force:
        e.velocity = vec3(need("velocity"), where + ".velocity", 1.0);
        e.duration_s = number_in(need("duration_s"), where + ".duration_s", 0, 10, true);
        break;
      case Kind::TargetJump: e.offset = vec3(need("offset"), where + ".offset", 0.5); break;
      case Kind::Delay:
        e.delay_s = number_in(need("delay_s"), where + ".delay_s", 0, 5, true);
        break;
      case Kind::Jitter:
        e.delay_s = n["delay_s"] ? number_in(n["delay_s"], where + ".delay_s", 0, 5, false) : 0.0;
        e.jitter_s = number_in(need("jitter_s"), where + ".jitter_s", 0, 5, true);
        break;
      case Kind::Drop: e.probability = number_in(need("probability"), where + ".probability", 0, 1, true); break;
      case Kind::Stall: break;
      case Kind::Person:   // the scene's walk: its length is the perturbation's (time to re-converge counts from its end)
        e.duration_s = n["duration_s"] ? number_in(n["duration_s"], where + ".duration_s", 0, 600, false) : 0.0;
        break;
    }
    if (is_temporal(e.kind)) {
      e.topic = text(need("topic"), where + ".topic");
      e.duration_s = number_in(need("duration_s"), where + ".duration_s", 0, 600, true);
      if (n["seed"]) e.seed = static_cast<uint64_t>(number_in(n["seed"], where + ".seed", 0, 9e15, false));
    }
    if (n["expect"]) {
      const std::string x = text(n["expect"], where + ".expect");
      if (x == "ride_through") e.expect = Expect::RideThrough;
      else if (x == "stop_until_started") e.expect = Expect::StopUntilStarted;
      else fail(n["expect"], where + ".expect", "unknown '" + x + "' (known: ride_through, stop_until_started)");
    }
    if (n["max_deviation_m"]) {
      if (e.expect != Expect::RideThrough) fail(n["max_deviation_m"], where + ".max_deviation_m", "only with expect: ride_through");
      e.max_deviation_m = number_in(n["max_deviation_m"], where + ".max_deviation_m", 0, 2, true);
    }
    if (n["restart_after_s"]) {
      if (e.expect != Expect::StopUntilStarted) fail(n["restart_after_s"], where + ".restart_after_s", "only with expect: stop_until_started");
      e.restart_after_s = number_in(n["restart_after_s"], where + ".restart_after_s", 0, 600, true);
    }
    return e;
  }

private:
  std::string file_;
};

}  // namespace

Schedule parse_schedule(const std::string& text, const std::string& file) { return Reader(file).read(text); }

Schedule load_schedule(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw ScheduleError(path + ": cannot read the schedule file");
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_schedule(ss.str(), path);
}

}  // namespace pbd::perturb
