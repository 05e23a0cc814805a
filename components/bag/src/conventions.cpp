#include <pbd/bag/conventions.hpp>

#include <cerrno>
#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace pbd::bag {
namespace {

std::string seconds_text(double s) {
  std::ostringstream o;
  o.precision(17);
  o << s;
  return o.str();
}

[[noreturn]] void bad(const std::string& where, const char* key, const std::string& value, const char* expected) {
  throw Error(where + ": metadata `" + key + "` = \"" + value + "\": expected " + expected);
}

const std::string* find(const std::map<std::string, std::string>& m, const char* key) {
  auto it = m.find(key);
  return it == m.end() ? nullptr : &it->second;
}

double seconds_value(const std::map<std::string, std::string>& m, const char* key, const std::string& where) {
  const std::string* v = find(m, key);
  if (!v) return 0;
  errno = 0;
  char* end = nullptr;
  const double d = std::strtod(v->c_str(), &end);
  if (v->empty() || end != v->c_str() + v->size() || errno != 0 || !std::isfinite(d) || d < 0)
    bad(where, key, *v, "seconds >= 0 (0 = infinite)");
  return d;
}

}  // namespace

std::map<std::string, std::string> channel_metadata(const TopicInfo& t) {
  std::map<std::string, std::string> m;
  m[kKeyType] = t.type;
  m[kKeyKeyed] = t.keyed ? "true" : "false";
  m[kKeyReliability] = t.qos.reliable ? "reliable" : "best_effort";
  m[kKeyDurability] = t.qos.transient_local ? "transient_local" : "volatile";
  m[kKeyDeadline] = seconds_text(t.qos.deadline_s);
  m[kKeyLifespan] = seconds_text(t.qos.lifespan_s);
  m[kKeyOwnership] = t.qos.exclusive_ownership ? "exclusive" : "shared";
  m[kKeyStrength] = std::to_string(t.qos.ownership_strength);
  std::string rep;
  for (size_t i = 0; i < t.qos.representations.size(); ++i) rep += (i ? "," : "") + t.qos.representations[i];
  m[kKeyRepresentation] = rep;
  return m;
}

TopicInfo topic_info(const std::string& topic, const std::map<std::string, std::string>& m, const std::string& where) {
  TopicInfo t;
  t.topic = topic;
  const std::string* type = find(m, kKeyType);
  if (!type || type->empty()) throw Error(where + ": metadata `" + kKeyType + "` is missing (not a pbdds DDS channel)");
  t.type = *type;
  if (const std::string* v = find(m, kKeyKeyed)) {
    if (*v != "true" && *v != "false") bad(where, kKeyKeyed, *v, "true or false");
    t.keyed = *v == "true";
  }
  if (const std::string* v = find(m, kKeyReliability)) {
    if (*v != "reliable" && *v != "best_effort") bad(where, kKeyReliability, *v, "reliable or best_effort");
    t.qos.reliable = *v == "reliable";
  }
  if (const std::string* v = find(m, kKeyDurability)) {
    if (*v != "volatile" && *v != "transient_local") bad(where, kKeyDurability, *v, "volatile or transient_local");
    t.qos.transient_local = *v == "transient_local";
  }
  t.qos.deadline_s = seconds_value(m, kKeyDeadline, where);
  t.qos.lifespan_s = seconds_value(m, kKeyLifespan, where);
  if (const std::string* v = find(m, kKeyOwnership)) {
    if (*v != "shared" && *v != "exclusive") bad(where, kKeyOwnership, *v, "shared or exclusive");
    t.qos.exclusive_ownership = *v == "exclusive";
  }
  if (const std::string* v = find(m, kKeyStrength)) {
    errno = 0;
    char* end = nullptr;
    const long long s = std::strtoll(v->c_str(), &end, 10);
    if (v->empty() || end != v->c_str() + v->size() || errno != 0 || s < INT32_MIN || s > INT32_MAX)
      bad(where, kKeyStrength, *v, "a 32-bit integer");
    t.qos.ownership_strength = static_cast<int32_t>(s);
  }
  if (const std::string* v = find(m, kKeyRepresentation)) {
    std::string item;
    std::istringstream in(*v);
    while (std::getline(in, item, ',')) {
      if (item != "XCDR1" && item != "XCDR2" && item != "XML") bad(where, kKeyRepresentation, *v, "a list of XCDR1, XCDR2, XML");
      t.qos.representations.push_back(item);
    }
  }
  return t;
}

std::string instance_topic(const std::string& topic) { return kInstanceTopicPrefix + topic; }

bool is_instance_channel(const std::string& topic, const std::string& message_encoding) {
  return message_encoding == kInstanceEncoding && topic.rfind(kInstanceTopicPrefix, 0) == 0;
}

std::array<uint8_t, kInstanceRecordSize> encode_instance(const InstanceRecord& r) {
  std::array<uint8_t, kInstanceRecordSize> b{};
  b[0] = r.kind == raw::Sample::Kind::Data ? 0 : r.kind == raw::Sample::Kind::Disposed ? 1 : 2;
  for (size_t i = 0; i < r.key.size(); ++i) b[1 + i] = r.key[i];
  return b;
}

bool decode_instance(const uint8_t* data, size_t size, InstanceRecord& out, std::string* error) {
  if (size != kInstanceRecordSize) {
    if (error) *error = "instance record of " + std::to_string(size) + " bytes (expected " + std::to_string(kInstanceRecordSize) + ")";
    return false;
  }
  if (data[0] > 2) {
    if (error) *error = "instance record kind byte " + std::to_string(data[0]) + " (expected 0 data, 1 disposed, 2 unregistered)";
    return false;
  }
  out.kind = data[0] == 0 ? raw::Sample::Kind::Data : data[0] == 1 ? raw::Sample::Kind::Disposed : raw::Sample::Kind::Unregistered;
  for (size_t i = 0; i < out.key.size(); ++i) out.key[i] = data[1 + i];
  return true;
}

std::string dropped_value(uint64_t reader, uint64_t queue) {
  return "reader=" + std::to_string(reader) + " queue=" + std::to_string(queue);
}

bool parse_dropped_value(const std::string& v, uint64_t& reader, uint64_t& queue) {
  unsigned long long r = 0, q = 0;
  int n = 0;
  if (std::sscanf(v.c_str(), "reader=%llu queue=%llu%n", &r, &q, &n) != 2 || static_cast<size_t>(n) != v.size()) {
    return false;
  }
  reader = r;
  queue = q;
  return true;
}

}  // namespace pbd::bag
