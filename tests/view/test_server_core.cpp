// pbd::view::ServerCore without sockets: what each client gets queued (serverInfo, advertise, message data,
// status replies), subscription bookkeeping and demand (which channels to read), the bounded per-client queue
// with drops counted and reported on a made-up clock, latched channels for late subscribers.
#include <pbd/view/server_core.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace pbd::view {
namespace {

using json = nlohmann::json;

Channel cdr_channel(const std::string& topic) { return {0, topic, "cdr", "pbd::msg::X", "struct X {};", "omgidl"}; }

/// Every frame queued for `c` now: texts parsed, binaries decoded.
struct Drained {
  std::vector<json> texts;
  std::vector<std::pair<MessageData, std::string>> data;   // header, payload
  std::vector<std::string> ops() const {
    std::vector<std::string> o;
    for (const auto& t : texts) o.push_back(t["op"]);
    return o;
  }
  std::vector<json> statuses() const {
    std::vector<json> o;
    for (const auto& t : texts)
      if (t["op"] == "status") o.push_back(t);
    return o;
  }
};
Drained drain(ServerCore& core, ClientId c) {
  Drained d;
  Frame f;
  while (core.pop(c, f)) {
    if (f.binary) {
      MessageData m;
      EXPECT_TRUE(decode_message_data(reinterpret_cast<const uint8_t*>(f.bytes.data()), f.bytes.size(), m));
      d.data.emplace_back(m, std::string(reinterpret_cast<const char*>(m.payload), m.size));
    } else {
      d.texts.push_back(json::parse(f.bytes));
    }
  }
  return d;
}
size_t publish(ServerCore& core, ChannelId ch, const std::string& payload, uint64_t ts = 1, int64_t now = 0) {
  return core.publish(ch, ts, reinterpret_cast<const uint8_t*>(payload.data()), payload.size(), now);
}

TEST(ViewCore, ConnectGetsServerInfoThenEveryChannel) {
  CoreOptions o;
  o.name = "test server";
  o.session_id = "abc";
  ServerCore core(o);
  const ChannelId a = core.add_channel(cdr_channel("robot/state"));
  const ChannelId b = core.add_channel(cdr_channel("models/ds"));
  EXPECT_NE(a, b);
  core.connect(1);
  Drained d = drain(core, 1);
  ASSERT_EQ(d.ops(), (std::vector<std::string>{"serverInfo", "advertise"}));
  EXPECT_EQ(d.texts[0]["name"], "test server");
  EXPECT_EQ(d.texts[0]["sessionId"], "abc");
  ASSERT_EQ(d.texts[1]["channels"].size(), 2u);
  EXPECT_EQ(d.texts[1]["channels"][0]["id"], a);
  EXPECT_EQ(d.texts[1]["channels"][1]["topic"], "models/ds");
  // a channel added later is advertised to connected clients; one removed is unadvertised
  const ChannelId c = core.add_channel(cdr_channel("task/target"));
  EXPECT_TRUE(core.remove_channel(b));
  EXPECT_FALSE(core.remove_channel(b));
  d = drain(core, 1);
  ASSERT_EQ(d.ops(), (std::vector<std::string>{"advertise", "unadvertise"}));
  EXPECT_EQ(d.texts[0]["channels"][0]["id"], c);
  EXPECT_EQ(d.texts[1]["channelIds"], json::array({b}));
  EXPECT_EQ(core.stats().channels, 2u);
}

TEST(ViewCore, SubscriptionsDriveDemandAndDelivery) {
  ServerCore core;
  const ChannelId ch = core.add_channel(cdr_channel("robot/state"));
  core.connect(1);
  core.connect(2);
  drain(core, 1);
  drain(core, 2);
  EXPECT_FALSE(core.wanted(ch));
  EXPECT_EQ(publish(core, ch, "nobody"), 0u);   // nothing queued for anybody
  EXPECT_EQ(core.stats().published, 0u);

  core.on_text(1, encode_subscribe({{10, ch}}), 0);
  EXPECT_TRUE(core.wanted(ch));
  EXPECT_EQ(core.take_demand_changes(), std::vector<ChannelId>{ch});
  core.on_text(2, encode_subscribe({{20, ch}}), 0);
  EXPECT_TRUE(core.take_demand_changes().empty());   // already wanted

  EXPECT_EQ(publish(core, ch, "abc", 12345), 2u);
  Drained d1 = drain(core, 1), d2 = drain(core, 2);
  ASSERT_EQ(d1.data.size(), 1u);
  EXPECT_EQ(d1.data[0].first.subscription, 10u);
  EXPECT_EQ(d1.data[0].first.timestamp_ns, 12345u);
  EXPECT_EQ(d1.data[0].second, "abc");
  ASSERT_EQ(d2.data.size(), 1u);
  EXPECT_EQ(d2.data[0].first.subscription, 20u);
  EXPECT_TRUE(d1.texts.empty());

  core.on_text(1, encode_unsubscribe({10}), 0);
  EXPECT_TRUE(core.wanted(ch));   // client 2 still watches
  EXPECT_TRUE(core.take_demand_changes().empty());
  core.disconnect(2);             // a client that goes takes its demand with it
  EXPECT_FALSE(core.wanted(ch));
  EXPECT_EQ(core.take_demand_changes(), std::vector<ChannelId>{ch});
  EXPECT_EQ(publish(core, ch, "x"), 0u);
  EXPECT_TRUE(drain(core, 1).data.empty());
  EXPECT_EQ(core.stats().clients, 1u);
  EXPECT_EQ(core.stats().connections, 2u);
}

TEST(ViewCore, RemovedChannelEndsItsSubscriptionsAndDemand) {
  ServerCore core;
  const ChannelId ch = core.add_channel(cdr_channel("robot/state"));
  core.connect(1);
  core.on_text(1, encode_subscribe({{1, ch}}), 0);
  core.take_demand_changes();
  core.remove_channel(ch);
  EXPECT_EQ(core.take_demand_changes(), std::vector<ChannelId>{ch});
  EXPECT_EQ(core.client_stats(1).subscriptions, 0u);
  // the subscription id is free again for another channel
  const ChannelId ch2 = core.add_channel(cdr_channel("robot/state"));
  drain(core, 1);
  core.on_text(1, encode_subscribe({{1, ch2}}), 0);
  EXPECT_TRUE(drain(core, 1).statuses().empty());
  EXPECT_TRUE(core.wanted(ch2));
}

TEST(ViewCore, BadRequestsGetAStatusAndTheClientStays) {
  ServerCore core;
  const ChannelId ch = core.add_channel(cdr_channel("robot/state"));
  core.connect(1);
  drain(core, 1);
  core.on_text(1, "{oops", 0);
  core.on_text(1, R"({"op":"frobnicate"})", 0);
  core.on_text(1, R"({"op":"advertise","channels":[]})", 0);
  core.on_text(1, encode_subscribe({{1, 999}}), 0);
  core.on_text(1, encode_subscribe({{1, ch}}), 0);   // ok
  core.on_text(1, encode_subscribe({{1, ch}}), 0);   // id in use
  core.on_text(1, encode_subscribe({{2, ch}}), 0);   // channel already subscribed
  core.on_text(1, encode_unsubscribe({77}), 0);
  const uint8_t bin[] = {1, 0, 0, 0, 0};
  core.on_binary(1, bin, sizeof bin, 0);
  core.on_text(1, std::string(100000, '{'), 0);     // oversized
  const auto st = drain(core, 1).statuses();
  ASSERT_EQ(st.size(), 9u);
  auto msg = [&](size_t i) { return st[i]["message"].get<std::string>(); };
  EXPECT_EQ(st[0]["level"], 2);
  EXPECT_NE(msg(0).find("malformed JSON at byte 1"), std::string::npos) << msg(0);
  EXPECT_NE(msg(1).find("unknown operation `frobnicate`"), std::string::npos) << msg(1);
  EXPECT_NE(msg(2).find("operation `advertise` is not supported"), std::string::npos) << msg(2);
  EXPECT_NE(msg(3).find("channel 999 is not advertised"), std::string::npos) << msg(3);
  EXPECT_NE(msg(4).find("subscription id 1 is already in use"), std::string::npos) << msg(4);
  EXPECT_EQ(st[5]["level"], 1);
  EXPECT_NE(msg(5).find("is already subscribed as subscription 1"), std::string::npos) << msg(5);
  EXPECT_NE(msg(6).find("subscription 77 is unknown"), std::string::npos) << msg(6);
  EXPECT_NE(msg(7).find("binary client message (5 bytes, opcode 1)"), std::string::npos) << msg(7);
  EXPECT_NE(msg(8).find("message of 100000 bytes exceeds the limit of 65536"), std::string::npos) << msg(8);
  EXPECT_EQ(core.client_stats(1).refused, 9u);
  // still served
  EXPECT_EQ(publish(core, ch, "ok"), 1u);
  EXPECT_EQ(drain(core, 1).data.size(), 1u);
  EXPECT_FALSE(core.should_close(1));
}

TEST(ViewCore, ASlowClientLosesMessagesCountedAndToldOthersGetEverything) {
  CoreOptions o;
  o.queue_messages = 4;
  o.report_period_ns = 1000;
  ServerCore core(o);
  const ChannelId ch = core.add_channel(cdr_channel("robot/state"));
  core.connect(1);   // slow: never pops
  core.connect(2);   // fast: pops after every message
  drain(core, 2);
  core.on_text(1, encode_subscribe({{1, ch}}), 0);
  core.on_text(2, encode_subscribe({{1, ch}}), 0);
  uint64_t fast = 0;
  for (int i = 0; i < 10; ++i) {
    publish(core, ch, "m" + std::to_string(i), static_cast<uint64_t>(i), /*now*/ 100 * i);
    fast += drain(core, 2).data.size();
  }
  EXPECT_EQ(fast, 10u);
  EXPECT_EQ(core.client_stats(2).dropped, 0u);
  const ClientStats s = core.client_stats(1);
  EXPECT_EQ(s.dropped, 6u);
  EXPECT_EQ(core.stats().dropped, 6u);
  const Drained d = drain(core, 1);
  ASSERT_EQ(d.data.size(), 4u);   // the first four, in order
  for (size_t i = 0; i < 4; ++i) EXPECT_EQ(d.data[i].second, "m" + std::to_string(i));
  // told at the first drop (t = 400), then not again within the period: drops at 500..900 wait
  const auto st = d.statuses();
  ASSERT_EQ(st.size(), 1u);
  EXPECT_EQ(st[0]["level"], 1);
  EXPECT_EQ(st[0]["id"], "pbd.view.dropped");
  EXPECT_NE(st[0]["message"].get<std::string>().find("dropped 1 messages (1 of `robot/state`"), std::string::npos)
      << st[0]["message"];
  // the drops at 500..900 are reported in one message once the period has passed (t = 1400)
  EXPECT_EQ(publish(core, ch, "late", 10, 1400), 2u);
  EXPECT_EQ(drain(core, 2).data.size(), 1u);
  const Drained d2 = drain(core, 1);
  ASSERT_EQ(d2.data.size(), 1u);
  const auto st2 = d2.statuses();
  ASSERT_EQ(st2.size(), 1u);
  EXPECT_NE(st2[0]["message"].get<std::string>().find("dropped 5 messages (5 of `robot/state`"), std::string::npos)
      << st2[0]["message"];
  EXPECT_NE(st2[0]["message"].get<std::string>().find("6 in all"), std::string::npos) << st2[0]["message"];
}

TEST(ViewCore, ByteLimitBoundsTheQueueToo) {
  CoreOptions o;
  o.queue_messages = 1000;
  o.queue_bytes = 3 * (kMessageDataHeader + 100);
  ServerCore core(o);
  const ChannelId ch = core.add_channel(cdr_channel("kinect/depth"));
  core.connect(1);
  core.on_text(1, encode_subscribe({{1, ch}}), 0);
  for (int i = 0; i < 5; ++i) publish(core, ch, std::string(100, 'x'));
  EXPECT_EQ(core.client_stats(1).queued_bytes, 3 * (kMessageDataHeader + 100));
  EXPECT_EQ(core.client_stats(1).dropped, 2u);
  // one frame larger than the limit still goes when the queue is empty (else it could never be sent)
  drain(core, 1);
  EXPECT_EQ(publish(core, ch, std::string(1000, 'y')), 1u);
}

TEST(ViewCore, AClientThatReadsNothingAtAllIsMarkedForClosing) {
  CoreOptions o;
  o.max_text_queued = 5;
  ServerCore core(o);
  core.connect(1);   // serverInfo: 1 queued
  for (int i = 0; i < 3; ++i) core.on_text(1, "bad", 0);
  EXPECT_FALSE(core.should_close(1));
  for (int i = 0; i < 3; ++i) core.on_text(1, "bad", 0);
  EXPECT_TRUE(core.should_close(1));
  EXPECT_EQ(core.client_stats(1).queued, 0u);   // no message data; the control queue is bounded
}

TEST(ViewCore, LatchedChannelGivesALateSubscriberTheLastMessage) {
  ServerCore core;
  const ChannelId latched = core.add_channel(cdr_channel("models/ds"), true);
  const ChannelId plain = core.add_channel(cdr_channel("robot/state"), false);
  publish(core, latched, "model v1", 5);
  publish(core, latched, "model v2", 6);
  publish(core, plain, "state", 7);
  core.connect(1);
  drain(core, 1);
  core.on_text(1, encode_subscribe({{1, latched}, {2, plain}}), 0);
  const Drained d = drain(core, 1);
  ASSERT_EQ(d.data.size(), 1u);
  EXPECT_EQ(d.data[0].second, "model v2");
  EXPECT_EQ(d.data[0].first.timestamp_ns, 6u);
  EXPECT_EQ(d.data[0].first.subscription, 1u);
}

}  // namespace
}  // namespace pbd::view
