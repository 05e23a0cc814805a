// pbd::view — the Foxglove WebSocket protocol (`foxglove.websocket.v1`) as plain functions: JSON control
// messages and binary message frames, encoded and decoded without a socket, a thread or DDS.
//
// What this server speaks (the public specification's subset for a live view):
//   server → client, JSON text:  serverInfo, status, advertise, unadvertise
//   server → client, binary:     opcode 0x01 message data: u32 subscription id, u64 timestamp [ns], payload
//                                (little-endian)
//   client → server, JSON text:  subscribe {subscriptions: [{id, channelId}]}, unsubscribe {subscriptionIds}
// Other client operations of the specification (client publishing, parameters, services, connection graph,
// assets) are decoded as `Other` with their name, and refused by the server with a status message: it
// announces no capability for them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace pbd::view {

inline constexpr const char* kSubprotocol = "foxglove.websocket.v1";   ///< the WebSocket subprotocol
inline constexpr uint8_t kOpMessageData = 0x01;                        ///< server binary opcode
inline constexpr size_t kMessageDataHeader = 1 + 4 + 8;                ///< opcode, subscription id, timestamp

using ChannelId = uint32_t;
using SubscriptionId = uint32_t;

/// An advertised channel.
struct Channel {
  ChannelId id = 0;
  std::string topic;              ///< "robot/state", "view/tcp_path"
  std::string encoding;           ///< message encoding: "cdr" or "json"
  std::string schema_name;        ///< "pbd::msg::RobotState", "foxglove.SceneUpdate"
  std::string schema;             ///< IDL text (omgidl) or JSON Schema text (jsonschema)
  std::string schema_encoding;    ///< "omgidl" or "jsonschema"
};

/// Status levels of the specification.
enum class StatusLevel { Info = 0, Warning = 1, Error = 2 };

/// One entry of a subscribe message.
struct Subscription {
  SubscriptionId id = 0;
  ChannelId channel = 0;
};

/// A decoded client text message.
struct ClientMessage {
  enum class Op { Subscribe, Unsubscribe, Other };
  Op op = Op::Other;
  std::string name;                        ///< the `op` text as sent
  std::vector<Subscription> subscribe;     ///< Op::Subscribe
  std::vector<SubscriptionId> unsubscribe; ///< Op::Unsubscribe
};

/// Limits of the decoder (a client's message is untrusted input).
struct DecodeLimits {
  size_t max_text_bytes = 64 * 1024;       ///< longer messages are refused before parsing
  size_t max_entries = 10000;              ///< subscriptions / subscription ids in one message
};

/// Decodes one client text message. False with `error` saying what is wrong and where: "malformed JSON at
/// byte 17: ...", "`subscriptions[2].channelId`: not an unsigned 32-bit integer (got -1)", "no string `op`",
/// "message of 70000 bytes exceeds the limit of 65536". Never throws.
bool decode_client_text(std::string_view text, ClientMessage& out, std::string& error,
                        const DecodeLimits& limits = {});

/// serverInfo. `capabilities` and `encodings` (client publishing encodings) may be empty.
std::string encode_server_info(const std::string& name, const std::vector<std::string>& capabilities,
                               const std::vector<std::string>& encodings,
                               const std::map<std::string, std::string>& metadata, const std::string& session_id);
/// status (`id` omitted when empty).
std::string encode_status(StatusLevel level, const std::string& message, const std::string& id = "");
/// advertise of `channels`.
std::string encode_advertise(const std::vector<Channel>& channels);
/// unadvertise of `ids`.
std::string encode_unadvertise(const std::vector<ChannelId>& ids);
/// Client side (tests, tools): subscribe / unsubscribe text.
std::string encode_subscribe(const std::vector<Subscription>& subscriptions);
std::string encode_unsubscribe(const std::vector<SubscriptionId>& ids);

/// The binary message data frame into `out` (resized; reuses its capacity).
void encode_message_data(SubscriptionId sub, uint64_t timestamp_ns, const uint8_t* payload, size_t size,
                         std::vector<uint8_t>& out);
/// A message data frame decoded in place (payload points into `data`); false with `error` for another
/// opcode or a frame shorter than its header.
struct MessageData {
  SubscriptionId subscription = 0;
  uint64_t timestamp_ns = 0;
  const uint8_t* payload = nullptr;
  size_t size = 0;
};
bool decode_message_data(const uint8_t* data, size_t size, MessageData& out, std::string* error = nullptr);

}  // namespace pbd::view
