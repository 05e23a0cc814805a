// pbd — XML QoS profiles read with tinyxml2 (the parser Fast DDS itself uses), and the DDS request/offer
// compatibility rules.
#include "qos_profiles.hpp"

#include <tinyxml2.h>

#include <cstdlib>
#include <cstring>
#include <sstream>

namespace pbd::qos {

namespace {

const char* durability_name(int d) {
  switch (d) {
    case 0: return "volatile";
    case 1: return "transient-local";
    case 2: return "transient";
    case 3: return "persistent";
  }
  return "?";
}

std::string num(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

std::string text_of(const tinyxml2::XMLElement* e) {
  const char* t = e ? e->GetText() : nullptr;
  std::string s = t ? t : "";
  const size_t b = s.find_first_not_of(" \t\r\n");
  const size_t en = s.find_last_not_of(" \t\r\n");
  return b == std::string::npos ? std::string() : s.substr(b, en - b + 1);
}

const tinyxml2::XMLElement* child(const tinyxml2::XMLElement* e, const char* name) {
  return e ? e->FirstChildElement(name) : nullptr;
}

class Reader {
public:
  explicit Reader(ProfileFile& f) : f_(f) {}

  void error(const tinyxml2::XMLElement* e, const std::string& m) {
    f_.errors.push_back(f_.file + ":" + std::to_string(e ? e->GetLineNum() : 0) + ": " + m);
  }

  /// A <kind> with one of `allowed` (index returned), or -1 with an error.
  int kind(const tinyxml2::XMLElement* policy, const std::vector<const char*>& allowed, const std::string& what) {
    const tinyxml2::XMLElement* k = child(policy, "kind");
    const std::string v = text_of(k);
    for (size_t i = 0; i < allowed.size(); ++i) {
      if (v == allowed[i]) return static_cast<int>(i);
    }
    std::string list;
    for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
    error(k ? k : policy, what + " kind `" + v + "` is not one of " + list);
    return -1;
  }

  /// <period><sec>..</sec><nanosec>..</nanosec></period>: seconds, 0 for infinite; -1 on error.
  double duration(const tinyxml2::XMLElement* d, const std::string& what) {
    if (!d) return 0;
    const std::string sec = text_of(child(d, "sec"));
    const std::string nsec = text_of(child(d, "nanosec"));
    if (sec == "DURATION_INFINITY" || sec == "DURATION_INFINITE_SEC" || nsec == "DURATION_INFINITE_NSEC") return 0;
    char* end = nullptr;
    const double s = sec.empty() ? 0 : std::strtod(sec.c_str(), &end);
    if (!sec.empty() && *end != '\0') {
      error(child(d, "sec"), what + ": `" + sec + "` is not a number of seconds");
      return -1;
    }
    const double ns = nsec.empty() ? 0 : std::strtod(nsec.c_str(), &end);
    if (!nsec.empty() && *end != '\0') {
      error(child(d, "nanosec"), what + ": `" + nsec + "` is not a number of nanoseconds");
      return -1;
    }
    if (s >= 2147483647.0) return 0;   // Fast DDS's c_TimeInfinite seconds
    return s + ns * 1e-9;
  }

  void endpoint(const tinyxml2::XMLElement* e, bool writer) {
    Profile p;
    p.writer = writer;
    p.line = e->GetLineNum();
    const char* name = e->Attribute("profile_name");
    if (!name || !*name) {
      error(e, std::string("<") + e->Name() + "> without a profile_name");
      return;
    }
    p.name = name;
    // Fast DDS's defaults for what an XML profile does not set: a writer is reliable and transient-local,
    // a reader best-effort and volatile; deadlines infinite, ownership shared, XCDR1.
    p.qos.reliable = writer;
    p.qos.durability = writer ? 1 : 0;
    p.qos.origin = std::string("profile `") + name + "` (" + f_.file + ":" + std::to_string(p.line) + ")";
    if (const tinyxml2::XMLElement* q = child(e, "qos")) {
      for (const tinyxml2::XMLElement* pol = q->FirstChildElement(); pol; pol = pol->NextSiblingElement()) {
        const std::string n = pol->Name();
        if (n == "reliability") {
          const int k = kind(pol, {"BEST_EFFORT", "RELIABLE"}, "reliability");
          if (k >= 0) p.qos.reliable = k == 1;
          p.qos.lines["reliability"] = pol->GetLineNum();
        } else if (n == "durability") {
          const int k = kind(pol, {"VOLATILE", "TRANSIENT_LOCAL", "TRANSIENT", "PERSISTENT"}, "durability");
          if (k >= 0) p.qos.durability = k;
          p.qos.lines["durability"] = pol->GetLineNum();
        } else if (n == "deadline") {
          const double d = duration(child(pol, "period"), "deadline period");
          if (d >= 0) p.qos.deadline_s = d;
          p.qos.lines["deadline"] = pol->GetLineNum();
        } else if (n == "ownership") {
          const int k = kind(pol, {"SHARED", "EXCLUSIVE"}, "ownership");
          if (k >= 0) p.qos.exclusive = k == 1;
          p.qos.lines["ownership"] = pol->GetLineNum();
        } else if (n == "representation" || n == "data_representation") {
          error(pol, "profile `" + p.name + "`: <" + n + "> is not accepted by Fast DDS 2.9's XML parser (the whole file "
                     "would be refused); data representation cannot come from a profile");
        }
      }
    }
    if (f_.endpoints.count(p.name)) {
      error(e, "profile name `" + p.name + "` is used twice (first at line " +
                   std::to_string(f_.endpoints[p.name].line) + ")");
      return;
    }
    f_.endpoints[p.name] = p;
  }

  void profiles(const tinyxml2::XMLElement* ps) {
    for (const tinyxml2::XMLElement* e = ps->FirstChildElement(); e; e = e->NextSiblingElement()) {
      const std::string n = e->Name();
      if (const char* name = e->Attribute("profile_name")) f_.names.push_back(name);
      if (n == "data_writer" || n == "publisher") endpoint(e, true);
      if (n == "data_reader" || n == "subscriber") endpoint(e, false);
    }
  }

private:
  ProfileFile& f_;
};

}  // namespace

ProfileFile parse_profiles(const std::string& file) {
  ProfileFile f;
  f.file = file;
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(file.c_str()) != tinyxml2::XML_SUCCESS) {
    f.errors.push_back(file + ":" + std::to_string(doc.ErrorLineNum()) + ": not valid XML: " +
                       (doc.ErrorStr() ? doc.ErrorStr() : "unknown error"));
    return f;
  }
  Reader r(f);
  const tinyxml2::XMLElement* root = doc.RootElement();
  const std::string rn = root ? root->Name() : "";
  if (rn == "dds") {
    bool any = false;
    for (const tinyxml2::XMLElement* ps = root->FirstChildElement("profiles"); ps; ps = ps->NextSiblingElement("profiles")) {
      r.profiles(ps);
      any = true;
    }
    if (!any) r.error(root, "<dds> has no <profiles>");
  } else if (rn == "profiles") {
    r.profiles(root);
  } else {
    r.error(root, "the root element is <" + rn + ">, expected <dds> or <profiles> (Fast DDS XML profiles)");
  }
  return f;
}

MatchQos from_spec(const QosSpec& q) {
  MatchQos m;
  m.reliable = q.reliability == QosSpec::Reliability::Reliable;
  m.durability = q.durability == QosSpec::Durability::TransientLocal ? 1 : 0;
  m.deadline_s = q.deadline_s;
  m.origin = "declared `" + q.describe() + "`";
  return m;
}

std::vector<std::string> incompatibilities(const MatchQos& w, const MatchQos& r) {
  std::vector<std::string> out;
  if (!w.reliable && r.reliable) {
    out.push_back("reliability: the writer is best-effort, the reader asks for reliable");
  }
  if (w.durability < r.durability) {
    out.push_back(std::string("durability: the writer is ") + durability_name(w.durability) + ", the reader asks for " +
                  durability_name(r.durability));
  }
  if (r.deadline_s > 0 && (w.deadline_s <= 0 || w.deadline_s > r.deadline_s)) {
    out.push_back("deadline: the reader asks for a sample at least every " + num(r.deadline_s) + " s, the writer offers " +
                  (w.deadline_s <= 0 ? std::string("no deadline") : "only every " + num(w.deadline_s) + " s"));
  }
  if (w.exclusive != r.exclusive) {
    out.push_back(std::string("ownership: the writer is ") + (w.exclusive ? "exclusive" : "shared") + ", the reader " +
                  (r.exclusive ? "exclusive" : "shared") + " (kinds must be equal)");
  }
  const std::string offered = w.representations.empty() ? "XCDR1" : w.representations.front();
  const std::vector<std::string> accepted = r.representations.empty() ? std::vector<std::string>{"XCDR1"} : r.representations;
  bool ok = false;
  std::string list;
  for (const auto& a : accepted) {
    ok = ok || a == offered;
    list += (list.empty() ? "" : ", ") + a;
  }
  if (!ok) out.push_back("data representation: the writer writes " + offered + ", the reader accepts " + list);
  return out;
}

}  // namespace pbd::qos
