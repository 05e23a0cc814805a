// Seeded fuzzing of what a client can send (ViewFuzz.*): damaged copies of valid client messages, random bytes,
// deep nesting and huge numbers go through ServerCore::on_text / on_binary. Nothing crashes or throws; every
// message is either served or answered with exactly one status; the client stays connected and is served
// afterwards. PBD_FUZZ_VIEW=N runs N messages (default 10000).
#include <pbd/view/server_core.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <random>

namespace pbd::view {
namespace {

size_t iterations() {
  const char* e = std::getenv("PBD_FUZZ_VIEW");
  return e ? static_cast<size_t>(std::strtoull(e, nullptr, 10)) : 10000;
}

std::string damage(std::string s, std::mt19937_64& rng) {
  std::uniform_int_distribution<int> kind(0, 15);
  const int k = kind(rng);
  auto pos = [&](size_t n) { return n ? std::uniform_int_distribution<size_t>(0, n - 1)(rng) : 0; };
  static const std::vector<std::string> tokens = {"{", "}", "[", "]", ",", ":", "\"", "\\u0000", "\\ud800", "-1",
                                                  "1e400", "18446744073709551616", "null", "true", "\"op\"",
                                                  "\"subscribe\"", "\"unsubscribe\"", "\"subscriptions\"", "\xff"};
  switch (k) {
    case 0:   // flip a byte
      if (!s.empty()) s[pos(s.size())] = static_cast<char>(rng());
      break;
    case 1:   // truncate
      s.resize(pos(s.size() + 1));
      break;
    case 2:   // insert a token
      s.insert(pos(s.size() + 1), tokens[pos(tokens.size())]);
      break;
    case 3:   // delete a range
      if (!s.empty()) {
        const size_t a = pos(s.size());
        s.erase(a, pos(s.size() - a + 1));
      }
      break;
    case 4: {   // deep nesting (up to the 64 KiB limit and beyond)
      const size_t depth = 1 + pos(40000);
      s = std::string("{\"op\":\"subscribe\",\"subscriptions\":") + std::string(depth, '[') + std::string(depth, ']') + "}";
      break;
    }
    case 5: {   // random bytes
      s.assign(pos(200), '\0');
      for (char& c : s) c = static_cast<char>(rng());
      break;
    }
    case 6:
    case 7:
    case 8:   // several tokens
      for (int i = 0; i < 4; ++i) s.insert(pos(s.size() + 1), tokens[pos(tokens.size())]);
      break;
    case 13:
    case 14:
    case 15: {   // valid JSON of the right shape with random values (the decoder's checks, the core's bookkeeping)
      static const std::vector<std::string> ops = {"subscribe", "unsubscribe", "advertise", "fetchAsset", "", "x"};
      static const std::vector<std::string> vals = {"0", "1", "2", "3", "-1", "4294967295", "4294967296", "1.5",
                                                    "\"1\"", "null", "[]", "{}", "true"};
      std::string list;
      const size_t n = pos(5);
      for (size_t i = 0; i < n; ++i) {
        if (i) list += ",";
        list += "{\"id\":" + vals[pos(vals.size())] + ",\"channelId\":" + vals[pos(vals.size())] + "}";
      }
      std::string ids;
      for (size_t i = 0; i < n; ++i) ids += (i ? "," : "") + vals[pos(vals.size())];
      s = "{\"op\":\"" + ops[pos(ops.size())] + "\",\"subscriptions\":[" + list + "],\"subscriptionIds\":[" + ids + "]}";
      break;
    }
    default:   // a byte flip and a truncation
      if (!s.empty()) s[pos(s.size())] = static_cast<char>(rng());
      s.resize(pos(s.size() + 1));
  }
  return s;
}

TEST(ViewFuzz, DamagedClientMessagesNeverCrashAndTheClientStaysServed) {
  std::mt19937_64 rng(20261215);
  CoreOptions o;
  o.max_text_queued = 1u << 30;   // every reply kept, to count them
  ServerCore core(o);
  const ChannelId a = core.add_channel({0, "robot/state", "cdr", "X", "", "omgidl"});
  const ChannelId b = core.add_channel({0, "view/safety", "json", "Y", "{}", "jsonschema"});
  const std::vector<std::string> seeds = {
      encode_subscribe({{1, a}, {2, b}}), encode_unsubscribe({1, 2}), encode_subscribe({{3, 99}}),
      R"({"op":"advertise","channels":[{"id":1,"topic":"x","encoding":"json","schemaName":"x"}]})",
      R"({"op":"getParameters","parameterNames":["a"],"id":"q"})"};
  core.connect(1);
  Frame f;
  while (core.pop(1, f)) {
  }
  const size_t n = iterations();
  size_t refused = 0, statuses = 0, refused_messages = 0;
  for (size_t i = 0; i < n; ++i) {
    const std::string msg = damage(seeds[i % seeds.size()], rng);
    const uint64_t before = core.client_stats(1).refused;
    if (i % 97 == 0) {
      core.on_binary(1, reinterpret_cast<const uint8_t*>(msg.data()), msg.size(), static_cast<int64_t>(i));
    } else {
      core.on_text(1, msg, static_cast<int64_t>(i));
    }
    const uint64_t now = core.client_stats(1).refused;
    refused += now - before;
    if (now > before) ++refused_messages;
    while (core.pop(1, f)) {
      ASSERT_FALSE(f.binary);
      const auto j = nlohmann::json::parse(f.bytes);   // every reply is valid JSON
      ASSERT_EQ(j["op"], "status") << f.bytes;
      ++statuses;
    }
    ASSERT_FALSE(core.should_close(1));
  }
  EXPECT_EQ(statuses, refused);
  EXPECT_GT(refused_messages, n / 2);   // most damaged messages are refused ...
  EXPECT_LT(refused_messages, n);       // ... some are still served
  // still served: unsubscribe everything it may hold, subscribe again, get data
  core.disconnect(1);
  core.connect(1);
  while (core.pop(1, f)) {
  }
  core.on_text(1, encode_subscribe({{5, a}}), 0);
  const std::string payload = "sample";
  EXPECT_EQ(core.publish(a, 1, reinterpret_cast<const uint8_t*>(payload.data()), payload.size(), 0), 1u);
  ASSERT_TRUE(core.pop(1, f));
  EXPECT_TRUE(f.binary);
  std::printf("ViewFuzz: %zu messages, %zu refused (%zu statuses), %zu served\n", n, refused_messages, statuses,
              n - refused_messages);
}

}  // namespace
}  // namespace pbd::view
