// pbd::view protocol messages (foxglove.websocket.v1) without a socket: the JSON the server sends, the binary
// message data frame byte for byte, and the client-message decoder's acceptances and refusals with their reasons.
#include <pbd/view/protocol.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace pbd::view {
namespace {

using json = nlohmann::json;

TEST(ViewProtocol, ServerMessagesAreTheSpecificationsJson) {
  const json info = json::parse(encode_server_info("pbd view", {}, {}, {{"target", "domain 37"}}, "s1"));
  EXPECT_EQ(info["op"], "serverInfo");
  EXPECT_EQ(info["name"], "pbd view");
  EXPECT_TRUE(info["capabilities"].is_array());
  EXPECT_TRUE(info["capabilities"].empty());
  EXPECT_EQ(info["metadata"]["target"], "domain 37");
  EXPECT_EQ(info["sessionId"], "s1");

  const json st = json::parse(encode_status(StatusLevel::Warning, "slow \"client\"", "pbd.view.dropped"));
  EXPECT_EQ(st["op"], "status");
  EXPECT_EQ(st["level"], 1);
  EXPECT_EQ(st["message"], "slow \"client\"");
  EXPECT_EQ(st["id"], "pbd.view.dropped");
  EXPECT_FALSE(json::parse(encode_status(StatusLevel::Error, "x")).contains("id"));

  const json adv = json::parse(encode_advertise({{3, "robot/state", "cdr", "pbd::msg::RobotState", "module pbd {};", "omgidl"},
                                                 {4, "view/safety", "json", "pbd.view.Safety", "{}", "jsonschema"}}));
  EXPECT_EQ(adv["op"], "advertise");
  ASSERT_EQ(adv["channels"].size(), 2u);
  EXPECT_EQ(adv["channels"][0]["id"], 3);
  EXPECT_EQ(adv["channels"][0]["topic"], "robot/state");
  EXPECT_EQ(adv["channels"][0]["encoding"], "cdr");
  EXPECT_EQ(adv["channels"][0]["schemaName"], "pbd::msg::RobotState");
  EXPECT_EQ(adv["channels"][0]["schema"], "module pbd {};");
  EXPECT_EQ(adv["channels"][0]["schemaEncoding"], "omgidl");
  EXPECT_EQ(adv["channels"][1]["schemaEncoding"], "jsonschema");

  const json un = json::parse(encode_unadvertise({3, 9}));
  EXPECT_EQ(un["op"], "unadvertise");
  EXPECT_EQ(un["channelIds"], json::array({3, 9}));
}

TEST(ViewProtocol, InvalidUtf8InTextIsReplacedNotThrown) {
  const std::string bad = std::string("topic \xff\xfe end");
  const json st = json::parse(encode_status(StatusLevel::Error, bad));
  EXPECT_NE(st["message"].get<std::string>().find("end"), std::string::npos);
}

TEST(ViewProtocol, MessageDataFrameIsLittleEndianWithHeader) {
  const uint8_t payload[] = {0xAA, 0xBB, 0xCC};
  std::vector<uint8_t> f;
  encode_message_data(0x01020304u, 0x1112131415161718ull, payload, sizeof payload, f);
  const std::vector<uint8_t> expected = {0x01, 0x04, 0x03, 0x02, 0x01, 0x18, 0x17, 0x16, 0x15,
                                         0x14, 0x13, 0x12, 0x11, 0xAA, 0xBB, 0xCC};
  EXPECT_EQ(f, expected);
  MessageData m;
  ASSERT_TRUE(decode_message_data(f.data(), f.size(), m));
  EXPECT_EQ(m.subscription, 0x01020304u);
  EXPECT_EQ(m.timestamp_ns, 0x1112131415161718ull);
  ASSERT_EQ(m.size, 3u);
  EXPECT_EQ(m.payload[2], 0xCC);
  std::string error;
  EXPECT_FALSE(decode_message_data(f.data(), 12, m, &error));
  EXPECT_EQ(error, "binary frame of 12 bytes is shorter than the 13-byte header");
  f[0] = 2;
  EXPECT_FALSE(decode_message_data(f.data(), f.size(), m, &error));
  EXPECT_EQ(error, "binary opcode 2 is not message data (1)");
}

TEST(ViewProtocol, SubscribeAndUnsubscribeDecode) {
  ClientMessage m;
  std::string error;
  ASSERT_TRUE(decode_client_text(encode_subscribe({{0, 7}, {4294967295u, 8}}), m, error)) << error;
  EXPECT_EQ(m.op, ClientMessage::Op::Subscribe);
  ASSERT_EQ(m.subscribe.size(), 2u);
  EXPECT_EQ(m.subscribe[0].id, 0u);
  EXPECT_EQ(m.subscribe[0].channel, 7u);
  EXPECT_EQ(m.subscribe[1].id, 4294967295u);
  ASSERT_TRUE(decode_client_text(R"({"op":"unsubscribe","subscriptionIds":[5,6]})", m, error)) << error;
  EXPECT_EQ(m.op, ClientMessage::Op::Unsubscribe);
  EXPECT_EQ(m.unsubscribe, (std::vector<SubscriptionId>{5, 6}));
  ASSERT_TRUE(decode_client_text(R"({"op":"getParameters","parameterNames":[]})", m, error));
  EXPECT_EQ(m.op, ClientMessage::Op::Other);
  EXPECT_EQ(m.name, "getParameters");
}

TEST(ViewProtocol, BadClientMessagesAreRefusedWithTheReason) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{\"op\": \"subscribe\", ", "malformed JSON at byte 20: syntax error"},
      {"not json", "malformed JSON at byte 1"},   // `n` may begin `null`
      {"[1,2]", "not a JSON object"},
      {"{\"subscriptions\":[]}", "no string `op`"},
      {"{\"op\":5}", "no string `op`"},
      {"{\"op\":\"subscribe\"}", "no array `subscriptions`"},
      {"{\"op\":\"subscribe\",\"subscriptions\":{}}", "no array `subscriptions`"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":1}]}", "`subscriptions[0]`: needs `id` and `channelId`"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":1,\"channelId\":2},3]}", "`subscriptions[1]`: not an object"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":-1,\"channelId\":2}]}",
       "`subscriptions[0].id`: not an unsigned 32-bit integer (got -1)"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":1,\"channelId\":4294967296}]}",
       "`subscriptions[0].channelId`: not an unsigned 32-bit integer (got 4294967296)"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":1.5,\"channelId\":2}]}",
       "`subscriptions[0].id`: not an unsigned 32-bit integer (got 1.5)"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":[[[1]]],\"channelId\":2}]}",
       "`subscriptions[0].id`: not an unsigned 32-bit integer (got a array)"},
      {"{\"op\":\"unsubscribe\",\"subscriptionIds\":[\"1\"]}",
       "`subscriptionIds[0]`: not an unsigned 32-bit integer (got a string)"},
  };
  for (const auto& [text, reason] : cases) {
    ClientMessage m;
    std::string error;
    EXPECT_FALSE(decode_client_text(text, m, error)) << text;
    EXPECT_EQ(error.substr(0, reason.size()), reason) << text << " -> " << error;
  }
}

TEST(ViewProtocol, LimitsAreCheckedBeforeParsing) {
  DecodeLimits lim;
  lim.max_text_bytes = 100;
  lim.max_entries = 2;
  ClientMessage m;
  std::string error;
  EXPECT_FALSE(decode_client_text(std::string(101, ' '), m, error, lim));
  EXPECT_EQ(error, "message of 101 bytes exceeds the limit of 100");
  EXPECT_FALSE(decode_client_text(encode_unsubscribe({1, 2, 3}), m, error, lim));
  EXPECT_EQ(error, "`subscriptionIds` has 3 entries, more than the limit of 2");
  EXPECT_TRUE(decode_client_text(encode_unsubscribe({1, 2}), m, error, lim)) << error;
}

}  // namespace
}  // namespace pbd::view
