// The validator's view of QoS (composition/src/qos_profiles.hpp): XML profiles read with tinyxml2 agree
// with what Fast DDS itself makes of the same files, and the request/offer rules of every policy.
#include "qos_profiles.hpp"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>

#include <gtest/gtest.h>

namespace pbd::test {
namespace {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

double secs(const eprosima::fastrtps::Duration_t& d) {
  return d == eprosima::fastrtps::c_TimeInfinite ? 0 : d.seconds + d.nanosec * 1e-9;
}

TEST(QosProfiles, AgreeWithFastDdsOnEveryEndpointProfile) {
  for (const std::string& file : {std::string(PBD_SOURCE_DIR "/config/qos/pbdds.xml"),
                                 std::string(PBD_SOURCE_DIR "/tests/composition/bad/qos_conflict.xml")}) {
    SCOPED_TRACE(file);
    const qos::ProfileFile pf = qos::parse_profiles(file);
    ASSERT_TRUE(pf.errors.empty()) << pf.errors.front();
    ASSERT_FALSE(pf.endpoints.empty());
    auto* f = fdds::DomainParticipantFactory::get_instance();
    ASSERT_EQ(f->load_XML_profiles_file(file), ReturnCode_t::RETCODE_OK);
    fdds::DomainParticipantQos pq = f->get_default_participant_qos();
    auto* p = f->create_participant(64, pq);
    ASSERT_NE(p, nullptr);
    auto* pub = p->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    auto* sub = p->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    for (const auto& [name, prof] : pf.endpoints) {
      SCOPED_TRACE(name);
      if (prof.writer) {
        fdds::DataWriterQos q;
        ASSERT_EQ(pub->get_datawriter_qos_from_profile(name, q), ReturnCode_t::RETCODE_OK);
        EXPECT_EQ(prof.qos.reliable, q.reliability().kind == fdds::RELIABLE_RELIABILITY_QOS);
        EXPECT_EQ(prof.qos.durability, static_cast<int>(q.durability().kind));
        EXPECT_NEAR(prof.qos.deadline_s, secs(q.deadline().period), 1e-9);
        EXPECT_EQ(prof.qos.exclusive, q.ownership().kind == fdds::EXCLUSIVE_OWNERSHIP_QOS);
      } else {
        fdds::DataReaderQos q;
        ASSERT_EQ(sub->get_datareader_qos_from_profile(name, q), ReturnCode_t::RETCODE_OK);
        EXPECT_EQ(prof.qos.reliable, q.reliability().kind == fdds::RELIABLE_RELIABILITY_QOS);
        EXPECT_EQ(prof.qos.durability, static_cast<int>(q.durability().kind));
        EXPECT_NEAR(prof.qos.deadline_s, secs(q.deadline().period), 1e-9);
        EXPECT_EQ(prof.qos.exclusive, q.ownership().kind == fdds::EXCLUSIVE_OWNERSHIP_QOS);
      }
    }
    p->delete_contained_entities();
    f->delete_participant(p);
  }
}

TEST(QosProfiles, RequestOfferRulesPerPolicy) {
  qos::MatchQos w, r;
  EXPECT_TRUE(qos::incompatibilities(w, r).empty());
  r.reliable = true;
  ASSERT_EQ(qos::incompatibilities(w, r).size(), 1u);
  EXPECT_EQ(qos::incompatibilities(w, r)[0].rfind("reliability:", 0), 0u);
  w.reliable = true;
  r.durability = 1;
  EXPECT_EQ(qos::incompatibilities(w, r).at(0).rfind("durability:", 0), 0u);
  w.durability = 3;   // a stronger offer serves a weaker request
  EXPECT_TRUE(qos::incompatibilities(w, r).empty());
  r.deadline_s = 0.1;
  EXPECT_EQ(qos::incompatibilities(w, r).at(0).rfind("deadline:", 0), 0u);
  w.deadline_s = 0.05;
  EXPECT_TRUE(qos::incompatibilities(w, r).empty());
  w.exclusive = true;
  EXPECT_EQ(qos::incompatibilities(w, r).at(0).rfind("ownership:", 0), 0u);
  r.exclusive = true;
  w.representations = {"XCDR2"};
  EXPECT_EQ(qos::incompatibilities(w, r).at(0), "data representation: the writer writes XCDR2, the reader accepts XCDR1");
  r.representations = {"XCDR1", "XCDR2"};
  EXPECT_TRUE(qos::incompatibilities(w, r).empty());
}

}  // namespace
}  // namespace pbd::test
