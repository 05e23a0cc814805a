// pbd::raw: discovery callbacks (writers and topics appearing and going, with type name, keyed-ness and
// QoS), raw readers (serialized CDR with the encapsulation header, instance keys), raw writers (a keyed
// replay keeps the recorded instances, seen by a reader of the compiled type).
#include "../common/host_test_util.hpp"

#include <pbd/raw.hpp>
#include <pbd/runtime.hpp>
#include <pbd/topic_traits.hpp>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <thread>

namespace pbd::test {
namespace {

namespace fdds = eprosima::fastdds::dds;
using namespace std::chrono_literals;
using eprosima::fastrtps::types::ReturnCode_t;

Composition domain_composition(int domain) { return local_composition("raw-test", domain, "localhost"); }


/// A participant with compiled types (what a component or another program is to the raw side).
template <class T>
struct TypedPeer {
  using Tr = TopicTraits<T>;
  fdds::DomainParticipant* p = nullptr;
  fdds::TypeSupport ts{new typename Tr::PubSubType()};
  fdds::Topic* topic = nullptr;
  fdds::Publisher* pub = nullptr;
  fdds::Subscriber* sub = nullptr;

  TypedPeer(int domain, const std::string& topic_name) {
    p = create_participant(domain_composition(domain), "localhost", "typed-peer");
    ts->auto_fill_type_information(false);
    ts->auto_fill_type_object(false);
    ts.register_type(p);
    topic = p->create_topic(topic_name, Tr::type_name, fdds::TOPIC_QOS_DEFAULT);
    pub = p->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    sub = p->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  }
  ~TypedPeer() {
    p->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(p);
  }
  fdds::DataWriter* writer(bool reliable, bool transient_local, double deadline_s = 0, bool exclusive = false) {
    fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
    q.reliability().kind = reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
    q.durability().kind = transient_local ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
    q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = 10;
    if (deadline_s > 0) q.deadline().period = eprosima::fastrtps::Duration_t(deadline_s);
    if (exclusive) {
      q.ownership().kind = fdds::EXCLUSIVE_OWNERSHIP_QOS;
      q.ownership_strength().value = 7;
    }
    q.data_sharing().off();
    return pub->create_datawriter(topic, q);
  }
  fdds::DataReader* reader(bool reliable, bool transient_local) {
    fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
    q.reliability().kind = reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
    q.durability().kind = transient_local ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
    q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = 10;
    q.data_sharing().off();
    return sub->create_datareader(topic, q);
  }
  /// The serialized bytes (encapsulation header included) and key hash the compiled type gives.
  std::vector<uint8_t> bytes(T& s) {
    eprosima::fastrtps::rtps::SerializedPayload_t pl(ts->getSerializedSizeProvider(&s)());
    EXPECT_TRUE(ts->serialize(&s, &pl));
    return std::vector<uint8_t>(pl.data, pl.data + pl.length);
  }
  T decode(const std::vector<uint8_t>& b) {
    eprosima::fastrtps::rtps::SerializedPayload_t pl(static_cast<uint32_t>(b.size()));
    std::copy(b.begin(), b.end(), pl.data);
    pl.length = static_cast<uint32_t>(b.size());
    T s;
    EXPECT_TRUE(ts->deserialize(&pl, &s));
    return s;
  }
  raw::KeyHash key(T& s) {
    eprosima::fastrtps::rtps::InstanceHandle_t h;
    EXPECT_TRUE(ts->getKey(&s, &h, false));
    raw::KeyHash k;
    std::memcpy(k.data(), h.value, 16);
    return k;
  }
};

msg::ExampleSample example(const std::string& source, uint64_t seq) {
  msg::ExampleSample s;
  s.schema_version(TopicTraits<msg::ExampleSample>::schema_version);
  s.source(source);
  s.seq(seq);
  s.stamp_ns(static_cast<int64_t>(1000 + seq));
  s.values({1.5, -2.25, static_cast<double>(seq)});
  s.payload(std::vector<uint8_t>(17, static_cast<uint8_t>(seq)));
  return s;
}

struct Events {
  std::mutex m;
  std::vector<std::pair<raw::Endpoint, bool>> v;
  void add(const raw::Endpoint& e, bool alive) {
    std::lock_guard<std::mutex> l(m);
    v.emplace_back(e, alive);
  }
  size_t count(const std::string& topic, bool writer, bool alive) {
    std::lock_guard<std::mutex> l(m);
    size_t n = 0;
    for (const auto& [e, a] : v) n += e.topic == topic && e.writer == writer && a == alive;
    return n;
  }
  raw::Endpoint first(const std::string& topic, bool writer) {
    std::lock_guard<std::mutex> l(m);
    for (const auto& [e, a] : v) {
      if (e.topic == topic && e.writer == writer && a) return e;
    }
    return {};
  }
};

TEST(RawDiscovery, WritersAndTopicsAppearAndGoWithTypeKeyAndQos) {
  raw::Domain d(domain_composition(60), "localhost", "raw-discovery");
  Events endpoints, topics;
  d.on_endpoint([&](const raw::Endpoint& e, bool alive) { endpoints.add(e, alive); });
  d.on_topic_writers([&](const raw::Endpoint& e, bool alive) { topics.add(e, alive); });
  TypedPeer<msg::ExampleSample> peer(60, "raw/discovery");
  fdds::DataWriter* w1 = peer.writer(true, true, 0.5, true);
  ASSERT_TRUE(eventually([&] { return endpoints.count("raw/discovery", true, true) == 1; }));
  const raw::Endpoint e = endpoints.first("raw/discovery", true);
  EXPECT_EQ(e.type, "pbd::msg::ExampleSample");
  EXPECT_TRUE(e.keyed);
  EXPECT_TRUE(e.qos.reliable);
  EXPECT_TRUE(e.qos.transient_local);
  EXPECT_NEAR(e.qos.deadline_s, 0.5, 1e-9);
  EXPECT_TRUE(e.qos.exclusive_ownership);
  EXPECT_EQ(e.qos.ownership_strength, 7);
  EXPECT_FALSE(e.guid.empty());
  EXPECT_EQ(topics.count("raw/discovery", true, true), 1u);

  // A second writer of the topic: one more endpoint, no new topic event; a reader is reported too.
  fdds::DataWriter* w2 = peer.writer(false, false);
  fdds::DataReader* r = peer.reader(false, false);
  ASSERT_TRUE(eventually([&] { return endpoints.count("raw/discovery", true, true) == 2; }));
  ASSERT_TRUE(eventually([&] { return endpoints.count("raw/discovery", false, true) == 1; }));
  EXPECT_FALSE(endpoints.first("raw/discovery", false).qos.reliable);
  EXPECT_EQ(topics.count("raw/discovery", true, true), 1u);

  // A callback added late hears the present first.
  Events late;
  const int id = d.on_endpoint([&](const raw::Endpoint& x, bool alive) { late.add(x, alive); });
  ASSERT_TRUE(eventually([&] { return late.count("raw/discovery", true, true) == 2; }));
  d.remove_callback(id);

  peer.pub->delete_datawriter(w1);
  ASSERT_TRUE(eventually([&] { return endpoints.count("raw/discovery", true, false) == 1; }));
  EXPECT_EQ(topics.count("raw/discovery", true, false), 0u);   // w2 still writes it
  peer.pub->delete_datawriter(w2);
  ASSERT_TRUE(eventually([&] { return topics.count("raw/discovery", true, false) == 1; }));
  peer.sub->delete_datareader(r);
  ASSERT_TRUE(eventually([&] { return endpoints.count("raw/discovery", false, false) == 1; }));
  EXPECT_EQ(late.count("raw/discovery", true, false), 0u);   // removed: hears nothing more
  EXPECT_TRUE(d.endpoints().empty() || eventually([&] { return d.endpoints().empty(); }));
}

TEST(RawTopics, KeyedSamplesAsCdrWithKeysAndReplayKeepsInstances) {
  raw::Domain d(domain_composition(61), "localhost", "raw-keyed");
  TypedPeer<msg::ExampleSample> peer(61, "raw/keyed");
  fdds::DataWriter* w = peer.writer(true, true);
  ASSERT_NE(w, nullptr);
  // Readers are made from discovery, inside the callback (allowed: it runs on the Domain's thread).
  std::mutex m;
  std::unique_ptr<raw::Reader> reader;
  d.on_topic_writers([&](const raw::Endpoint& e, bool alive) {
    std::lock_guard<std::mutex> l(m);
    if (alive && e.topic == "raw/keyed") reader = d.reader(e);
  });
  ASSERT_TRUE(eventually([&] {
    std::lock_guard<std::mutex> l(m);
    return reader && reader->matched_writers() == 1;
  }));
  std::vector<msg::ExampleSample> sent;
  for (uint64_t i = 0; i < 6; ++i) {
    sent.push_back(example(i % 2 ? "left" : "right", i));
    ASSERT_TRUE(w->write(&sent.back()));
  }
  std::vector<raw::Sample> got;
  ASSERT_TRUE(eventually([&] {
    raw::Sample s;
    while (reader->wait(1ms) && reader->take(s)) got.push_back(s);
    return got.size() >= sent.size();
  }));
  ASSERT_EQ(got.size(), sent.size());
  // A keyed reader is taken instance by instance: put the samples back in sequence order.
  std::sort(got.begin(), got.end(), [&](const raw::Sample& a, const raw::Sample& b) {
    return peer.decode(a.cdr).seq() < peer.decode(b.cdr).seq();
  });
  for (size_t i = 0; i < sent.size(); ++i) {
    EXPECT_EQ(got[i].kind, raw::Sample::Kind::Data);
    EXPECT_EQ(got[i].cdr, peer.bytes(sent[i])) << i;   // exactly the writer's bytes
    ASSERT_GE(got[i].cdr.size(), 4u);
    EXPECT_EQ(got[i].cdr[0], 0);
    EXPECT_EQ(got[i].cdr[1], 1);                       // CDR_LE encapsulation
    EXPECT_TRUE(got[i].has_key);
    EXPECT_EQ(got[i].key, peer.key(sent[i])) << i;     // the instance key hash of the compiled type
    EXPECT_GT(got[i].source_time_ns, 0);
  }
  EXPECT_NE(got[0].key, got[1].key);
  EXPECT_EQ(reader->type(), "pbd::msg::ExampleSample");
  EXPECT_TRUE(reader->keyed());
  EXPECT_TRUE(reader->qos().reliable);

  // Replay on another topic: a reader of the compiled type sees the same values and the same instances.
  TypedPeer<msg::ExampleSample> replay_peer(61, "raw/keyed_replay");
  fdds::DataReader* tr = replay_peer.reader(true, false);
  raw::Qos q;
  q.reliable = true;
  auto rw = d.writer("raw/keyed_replay", "pbd::msg::ExampleSample", true, q);
  ASSERT_TRUE(rw->wait_matched(1, 10s));
  for (const auto& s : got) {
    std::string err;
    ASSERT_TRUE(rw->write(s, &err)) << err;
  }
  raw::Sample dispose = got[0];
  dispose.kind = raw::Sample::Kind::Disposed;
  ASSERT_TRUE(rw->write(dispose));
  size_t n = 0;
  bool disposed_seen = false;
  ASSERT_TRUE(eventually([&] {
    msg::ExampleSample s;
    fdds::SampleInfo info;
    while (tr->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      raw::KeyHash k;
      std::memcpy(k.data(), info.instance_handle.value, 16);
      if (!info.valid_data) {
        EXPECT_EQ(k, got[0].key);
        disposed_seen = info.instance_state == fdds::NOT_ALIVE_DISPOSED_INSTANCE_STATE;
        continue;
      }
      // Taken instance by instance: find the sample by its sequence number.
      const size_t i = static_cast<size_t>(s.seq());
      EXPECT_LT(i, sent.size());
      if (i >= sent.size()) continue;
      EXPECT_EQ(s, sent[i]) << i;
      EXPECT_EQ(k, got[i].key) << i;
      EXPECT_EQ(static_cast<int64_t>(info.source_timestamp.to_ns()), got[i].source_time_ns) << i;
      ++n;
    }
    return n == sent.size() && disposed_seen;
  }));
  // A keyed write without a key is refused with a message naming the topic.
  raw::Sample nokey = got[0];
  nokey.has_key = false;
  std::string err;
  EXPECT_FALSE(rw->write(nokey, &err));
  EXPECT_NE(err.find("raw/keyed_replay"), std::string::npos) << err;
}

TEST(RawTopics, UnkeyedSamplesBothWays) {
  raw::Domain d(domain_composition(62), "localhost", "raw-unkeyed");
  TypedPeer<msg::RecorderControl> peer(62, "raw/unkeyed");
  fdds::DataWriter* w = peer.writer(false, false);
  const auto e = d.wait_writer("raw/unkeyed", 10s);
  ASSERT_TRUE(e.has_value());
  EXPECT_FALSE(e->keyed);
  EXPECT_FALSE(e->qos.reliable);
  EXPECT_EQ(e->type, "pbd::msg::RecorderControl");
  auto r = d.reader(*e);
  ASSERT_TRUE(eventually([&] { return r->matched_writers() == 1; }));
  msg::RecorderControl c;
  c.schema_version(TopicTraits<msg::RecorderControl>::schema_version);
  c.dataset("lab");
  ASSERT_TRUE(w->write(&c));
  raw::Sample s;
  ASSERT_TRUE(eventually([&] { return r->wait(1ms) && r->take(s); }));
  EXPECT_FALSE(s.has_key);
  EXPECT_EQ(s.cdr, peer.bytes(c));
  // And back: raw bytes into a reader of the compiled type.
  fdds::DataReader* tr = peer.reader(false, false);
  auto rw = d.writer("raw/unkeyed", "pbd::msg::RecorderControl", false, raw::Qos{});
  ASSERT_TRUE(rw->wait_matched(1, 10s));
  c.dataset("replayed");
  raw::Sample out;
  out.cdr = peer.bytes(c);
  msg::RecorderControl back;
  fdds::SampleInfo info;
  ASSERT_TRUE(eventually([&] {
    rw->write(out);   // best-effort: repeat until one arrives
    std::this_thread::sleep_for(10ms);
    return tr->take_next_sample(&back, &info) == ReturnCode_t::RETCODE_OK && info.valid_data &&
           back.dataset() == "replayed";
  }));
}

TEST(RawTopics, RefusesATypeNameUsedWithTheOtherKeyedness) {
  raw::Domain d(domain_composition(63), "localhost", "raw-refuse");
  auto w = d.writer("raw/a", "x::T", true, raw::Qos{});
  try {
    auto r = d.reader("raw/b", "x::T", false, raw::Qos{});
    FAIL() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("x::T"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("raw/b"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace pbd::test
