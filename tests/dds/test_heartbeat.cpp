// Heartbeats of two compositions on one domain: same machine, process and component names, different
// compositions; each keeps its own instance on system/heartbeat (keyed by composition, host, machine,
// process, component), so neither overwrites the other and `pbd status` lists both.
#include <pbd/composition_loader.hpp>
#include <pbd/inspect.hpp>
#include <pbd/runtime.hpp>
#include <pbd/topic_traits.hpp>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <gtest/gtest.h>

#include <cstring>
#include <set>
#include <thread>

namespace pbd::test {
namespace {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

Composition lab(const std::string& name) {
  return load_composition_text("name: " + name + R"(
dds: { domain: 65, lease_announcement_s: 0.2 }
processes:
  - name: p
    components:
      - { type: example_source, name: source, params: { rate_hz: 5 } }
)",
                               name + ".yaml");
}

HostOptions quiet() {
  HostOptions o;
  o.min_level = Logger::Level::Error;
  o.heartbeat_period_s = 0.2;
  return o;
}

TEST(Heartbeat, TwoCompositionsOnOneDomainKeepTheirOwnInstances) {
  ProcessHost a(lab("lab-a"), "p", quiet());
  ProcessHost b(lab("lab-b"), "p", quiet());
  ASSERT_TRUE(a.start().ok);
  ASSERT_TRUE(b.start().ok);

  // A late reader that keeps one sample per instance: with a key that collides it would keep one.
  Composition c = lab("probe");
  auto* p = create_participant(c, "localhost", "heartbeat-probe");
  fdds::TypeSupport ts(new TopicTraits<msg::ComponentHeartbeat>::PubSubType());
  ts.register_type(p);
  auto* topic = p->create_topic(status_topic(), ts.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  auto* sub = p->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
  q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = 1;
  auto* r = sub->create_datareader(topic, q);
  ASSERT_NE(r, nullptr);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));   // several heartbeats of both
  std::set<std::string> compositions;
  std::set<std::string> instances;
  msg::ComponentHeartbeat hb;
  fdds::SampleInfo info;
  while (r->read_next_sample(&hb, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data || hb.name() != "source") continue;
    compositions.insert(hb.composition());
    std::string h(16, '\0');
    std::memcpy(&h[0], info.instance_handle.value, 16);
    instances.insert(h);
    EXPECT_EQ(hb.schema_version(), msg::ComponentHeartbeat_SCHEMA_VERSION);
    EXPECT_EQ(hb.process(), "p");
    EXPECT_EQ(hb.machine(), "localhost");
  }
  EXPECT_EQ(compositions, (std::set<std::string>{"lab-a", "lab-b"}));
  EXPECT_EQ(instances.size(), 2u);
  p->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(p);

  // `pbd status` shows both, each with its composition.
  const auto rows = inspect::collect_status(inspect::domain_target(65), 1.0);
  std::set<std::string> seen;
  for (const auto& row : rows) {
    if (row.component == "source") seen.insert(row.composition);
  }
  EXPECT_EQ(seen, (std::set<std::string>{"lab-a", "lab-b"}));
  EXPECT_NE(inspect::status_table(rows).find("lab-b"), std::string::npos);
  a.shutdown();
  b.shutdown();
}

}  // namespace
}  // namespace pbd::test
