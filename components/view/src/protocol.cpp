// pbd::view — foxglove.websocket.v1 messages (see protocol.hpp).
#include <pbd/view/protocol.hpp>

#include <nlohmann/json.hpp>

#include <cstring>
#include <limits>

namespace pbd::view {

namespace {

using json = nlohmann::json;

/// The value of `v` as an unsigned 32-bit id; false with `error` naming `path` and the value.
bool as_u32(const json& v, const std::string& path, uint32_t& out, std::string& error) {
  if (v.is_number_unsigned() && v.get<uint64_t>() <= std::numeric_limits<uint32_t>::max()) {
    out = static_cast<uint32_t>(v.get<uint64_t>());
    return true;
  }
  if (v.is_number_integer() && v.get<int64_t>() >= 0 && v.get<int64_t>() <= std::numeric_limits<uint32_t>::max()) {
    out = static_cast<uint32_t>(v.get<int64_t>());
    return true;
  }
  // numbers are shown, other values by their type only (never dumped: a value can be nested deeply)
  const std::string shown = v.is_number() ? v.dump() : std::string("a ") + v.type_name();
  error = "`" + path + "`: not an unsigned 32-bit integer (got " + shown + ")";
  return false;
}

/// The array `key` of `j`, at most `max` entries; nullptr with `error` otherwise.
const json* array_of(const json& j, const char* key, size_t max, std::string& error) {
  const auto it = j.find(key);
  if (it == j.end() || !it->is_array()) {
    error = std::string("no array `") + key + "`";
    return nullptr;
  }
  if (it->size() > max) {
    error = std::string("`") + key + "` has " + std::to_string(it->size()) + " entries, more than the limit of " +
            std::to_string(max);
    return nullptr;
  }
  return &*it;
}

void put_le(std::vector<uint8_t>& out, size_t at, uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) out[at + static_cast<size_t>(i)] = static_cast<uint8_t>(v >> (8 * i));
}

}  // namespace

bool decode_client_text(std::string_view text, ClientMessage& out, std::string& error, const DecodeLimits& limits) {
  out = ClientMessage{};
  if (text.size() > limits.max_text_bytes) {
    error = "message of " + std::to_string(text.size()) + " bytes exceeds the limit of " +
            std::to_string(limits.max_text_bytes);
    return false;
  }
  json j;
  try {
    j = json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    // e.byte is 1-based ("the byte index of the last read character")
    const std::string what = e.what();
    const auto colon = what.find("syntax error");
    error = "malformed JSON at byte " + std::to_string(e.byte > 0 ? e.byte - 1 : 0) + ": " +
            (colon != std::string::npos ? what.substr(colon) : what);
    return false;
  } catch (const std::exception& e) {
    error = std::string("malformed JSON: ") + e.what();
    return false;
  }
  try {
    if (!j.is_object()) {
      error = "not a JSON object";
      return false;
    }
    const auto op = j.find("op");
    if (op == j.end() || !op->is_string()) {
      error = "no string `op`";
      return false;
    }
    out.name = op->get<std::string>();
    if (out.name == "subscribe") {
      const json* subs = array_of(j, "subscriptions", limits.max_entries, error);
      if (!subs) return false;
      out.op = ClientMessage::Op::Subscribe;
      for (size_t i = 0; i < subs->size(); ++i) {
        const json& s = (*subs)[i];
        const std::string at = "subscriptions[" + std::to_string(i) + "]";
        if (!s.is_object()) {
          error = "`" + at + "`: not an object";
          return false;
        }
        const auto id = s.find("id");
        const auto ch = s.find("channelId");
        if (id == s.end() || ch == s.end()) {
          error = "`" + at + "`: needs `id` and `channelId`";
          return false;
        }
        Subscription sub;
        if (!as_u32(*id, at + ".id", sub.id, error) || !as_u32(*ch, at + ".channelId", sub.channel, error)) return false;
        out.subscribe.push_back(sub);
      }
      return true;
    }
    if (out.name == "unsubscribe") {
      const json* ids = array_of(j, "subscriptionIds", limits.max_entries, error);
      if (!ids) return false;
      out.op = ClientMessage::Op::Unsubscribe;
      for (size_t i = 0; i < ids->size(); ++i) {
        SubscriptionId id = 0;
        if (!as_u32((*ids)[i], "subscriptionIds[" + std::to_string(i) + "]", id, error)) return false;
        out.unsubscribe.push_back(id);
      }
      return true;
    }
    out.op = ClientMessage::Op::Other;
    return true;
  } catch (const std::exception& e) {   // defensive: json accessors on unexpected shapes
    error = std::string("unexpected message shape: ") + e.what();
    return false;
  }
}

std::string encode_server_info(const std::string& name, const std::vector<std::string>& capabilities,
                               const std::vector<std::string>& encodings,
                               const std::map<std::string, std::string>& metadata, const std::string& session_id) {
  json j = {{"op", "serverInfo"}, {"name", name}, {"capabilities", capabilities}, {"supportedEncodings", encodings},
            {"metadata", metadata}, {"sessionId", session_id}};
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string encode_status(StatusLevel level, const std::string& message, const std::string& id) {
  json j = {{"op", "status"}, {"level", static_cast<int>(level)}, {"message", message}};
  if (!id.empty()) j["id"] = id;
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string encode_advertise(const std::vector<Channel>& channels) {
  json list = json::array();
  for (const Channel& c : channels) {
    list.push_back({{"id", c.id}, {"topic", c.topic}, {"encoding", c.encoding}, {"schemaName", c.schema_name},
                    {"schema", c.schema}, {"schemaEncoding", c.schema_encoding}});
  }
  return json{{"op", "advertise"}, {"channels", list}}.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string encode_unadvertise(const std::vector<ChannelId>& ids) {
  return json{{"op", "unadvertise"}, {"channelIds", ids}}.dump();
}

std::string encode_subscribe(const std::vector<Subscription>& subscriptions) {
  json list = json::array();
  for (const Subscription& s : subscriptions) list.push_back({{"id", s.id}, {"channelId", s.channel}});
  return json{{"op", "subscribe"}, {"subscriptions", list}}.dump();
}

std::string encode_unsubscribe(const std::vector<SubscriptionId>& ids) {
  return json{{"op", "unsubscribe"}, {"subscriptionIds", ids}}.dump();
}

void encode_message_data(SubscriptionId sub, uint64_t timestamp_ns, const uint8_t* payload, size_t size,
                         std::vector<uint8_t>& out) {
  out.resize(kMessageDataHeader + size);
  out[0] = kOpMessageData;
  put_le(out, 1, sub, 4);
  put_le(out, 5, timestamp_ns, 8);
  if (size) std::memcpy(out.data() + kMessageDataHeader, payload, size);
}

bool decode_message_data(const uint8_t* data, size_t size, MessageData& out, std::string* error) {
  if (size < kMessageDataHeader) {
    if (error) *error = "binary frame of " + std::to_string(size) + " bytes is shorter than the 13-byte header";
    return false;
  }
  if (data[0] != kOpMessageData) {
    if (error) *error = "binary opcode " + std::to_string(data[0]) + " is not message data (1)";
    return false;
  }
  uint64_t sub = 0, ts = 0;
  for (int i = 3; i >= 0; --i) sub = (sub << 8) | data[1 + i];
  for (int i = 7; i >= 0; --i) ts = (ts << 8) | data[5 + i];
  out.subscription = static_cast<SubscriptionId>(sub);
  out.timestamp_ns = ts;
  out.payload = data + kMessageDataHeader;
  out.size = size - kMessageDataHeader;
  return true;
}

}  // namespace pbd::view
