// pbd::bag conventions: channel metadata round-trips every QoS policy a recording keeps; malformed metadata
// is refused naming the channel, key and value; instance records round-trip and refuse bad bytes.
#include <pbd/bag/conventions.hpp>

#include <gtest/gtest.h>

#include <random>

namespace pbd::bag {
namespace {

TEST(BagConventions, ChannelMetadataRoundTripsTypeKeyAndQos) {
  TopicInfo t;
  t.topic = "robot/state";
  t.type = "pbd::msg::RobotState";
  t.keyed = true;
  t.qos.reliable = true;
  t.qos.transient_local = true;
  t.qos.deadline_s = 0.1;
  t.qos.lifespan_s = 2.5;
  t.qos.exclusive_ownership = true;
  t.qos.ownership_strength = -7;
  t.qos.representations = {"XCDR2", "XCDR1"};
  const auto m = channel_metadata(t);
  EXPECT_EQ(m.at(kKeyType), "pbd::msg::RobotState");
  EXPECT_EQ(m.at(kKeyReliability), "reliable");
  const TopicInfo b = topic_info("robot/state", m, "x.mcap channel 1");
  EXPECT_EQ(b.topic, t.topic);
  EXPECT_EQ(b.type, t.type);
  EXPECT_TRUE(b.keyed);
  EXPECT_TRUE(b.qos.reliable);
  EXPECT_TRUE(b.qos.transient_local);
  EXPECT_DOUBLE_EQ(b.qos.deadline_s, 0.1);
  EXPECT_DOUBLE_EQ(b.qos.lifespan_s, 2.5);
  EXPECT_TRUE(b.qos.exclusive_ownership);
  EXPECT_EQ(b.qos.ownership_strength, -7);
  EXPECT_EQ(b.qos.representations, t.qos.representations);
  EXPECT_EQ(b.qos.describe(), t.qos.describe());

  TopicInfo d;   // defaults: best-effort volatile, XCDR1
  d.type = "Other";
  const TopicInfo e = topic_info("x", channel_metadata(d), "w");
  EXPECT_FALSE(e.keyed);
  EXPECT_FALSE(e.qos.reliable);
  EXPECT_FALSE(e.qos.transient_local);
  EXPECT_TRUE(e.qos.representations.empty());
}

TEST(BagConventions, MalformedMetadataNamesChannelKeyAndValue) {
  TopicInfo t;
  t.type = "T";
  const auto good = channel_metadata(t);
  const std::vector<std::pair<const char*, std::string>> cases = {
      {kKeyKeyed, "yes"},         {kKeyReliability, "RELIABLE"}, {kKeyDurability, "persistent"},
      {kKeyDeadline, "-1"},       {kKeyDeadline, "0.1s"},        {kKeyLifespan, "nan"},
      {kKeyOwnership, "owned"},   {kKeyStrength, "4294967296"},  {kKeyStrength, ""},
      {kKeyRepresentation, "XCDR3"}};
  for (const auto& [key, value] : cases) {
    auto m = good;
    m[key] = value;
    try {
      topic_info("robot/state", m, "run.mcap channel 4 `robot/state`");
      ADD_FAILURE() << key << " = " << value << " was accepted";
    } catch (const Error& e) {
      const std::string w = e.what();
      EXPECT_NE(w.find("run.mcap channel 4"), std::string::npos) << w;
      EXPECT_NE(w.find(key), std::string::npos) << w;
      EXPECT_NE(w.find("\"" + value + "\""), std::string::npos) << w;
    }
  }
  auto m = good;
  m.erase(kKeyType);
  EXPECT_THROW(topic_info("x", m, "w"), Error);
}

TEST(BagConventions, InstanceRecordsRoundTripAndRefuseOtherBytes) {
  std::mt19937 rng(11);
  for (int i = 0; i < 300; ++i) {
    InstanceRecord r;
    r.kind = static_cast<raw::Sample::Kind>(i % 3);
    for (auto& k : r.key) k = static_cast<uint8_t>(rng());
    const auto b = encode_instance(r);
    InstanceRecord o;
    ASSERT_TRUE(decode_instance(b.data(), b.size(), o));
    EXPECT_EQ(o.kind, r.kind);
    EXPECT_EQ(o.key, r.key);
  }
  std::vector<uint8_t> bytes(64);
  int refused = 0;
  for (int i = 0; i < 2000; ++i) {   // random sizes and kind bytes: refused with a reason, never read past the end
    const size_t n = rng() % bytes.size();
    for (size_t j = 0; j < n; ++j) bytes[j] = static_cast<uint8_t>(rng());
    InstanceRecord o;
    std::string err;
    if (!decode_instance(bytes.data(), n, o, &err)) {
      ++refused;
      EXPECT_FALSE(err.empty());
    } else {
      EXPECT_EQ(n, kInstanceRecordSize);
      EXPECT_LE(bytes[0], 2);
    }
  }
  EXPECT_GT(refused, 1900);
  EXPECT_EQ(instance_topic("robot/state"), "_pbd/instances/robot/state");
  EXPECT_TRUE(is_instance_channel(instance_topic("a"), kInstanceEncoding));
  EXPECT_FALSE(is_instance_channel("a", kInstanceEncoding));
  EXPECT_FALSE(is_instance_channel(instance_topic("a"), "cdr"));
}

}  // namespace
}  // namespace pbd::bag
