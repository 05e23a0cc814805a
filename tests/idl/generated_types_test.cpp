// Every generated topic type against the introspection library: keyed flags, versions, IDL text, and
// a CDR round trip  introspection-encode -> fastddsgen deserialize -> fastddsgen serialize -> decode.
#include "test_fill.hpp"

#include <pbd/idl/idl_text.hpp>
#include <pbd/idl/introspect.hpp>
#include <pbd/topic_traits.hpp>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <random>
#include <tuple>

namespace {

using pbd::idl::TypeLibrary;
using pbd::idl::Value;
using eprosima::fastrtps::rtps::SerializedPayload_t;

#define PBD_TEST_TYPE(Name) , pbd::msg::Name
using AllTopicTypes = ::testing::Types<void PBD_IDL_FOR_EACH_TOPIC_TYPE(PBD_TEST_TYPE)>;
#undef PBD_TEST_TYPE

// Serializes through the generated PubSubType.
template <class T>
std::vector<uint8_t> pst_serialize(T& sample) {
  typename pbd::TopicTraits<T>::PubSubType pst;
  SerializedPayload_t payload(pst.getSerializedSizeProvider(&sample)());
  EXPECT_TRUE(pst.serialize(&sample, &payload));
  return std::vector<uint8_t>(payload.data, payload.data + payload.length);
}

template <class T>
bool pst_deserialize(const std::vector<uint8_t>& bytes, T& sample) {
  typename pbd::TopicTraits<T>::PubSubType pst;
  SerializedPayload_t payload(static_cast<uint32_t>(bytes.size()));
  std::memcpy(payload.data, bytes.data(), bytes.size());
  payload.length = static_cast<uint32_t>(bytes.size());
  return pst.deserialize(&payload, &sample);
}

template <class T>
class TopicType : public ::testing::Test {};
struct TypeNames {
  template <class T>
  static std::string GetName(int) {
    if constexpr (std::is_void_v<T>) return "none";
    else return std::string(pbd::TopicTraits<T>::type_name).substr(10);
  }
};
TYPED_TEST_SUITE(TopicType, AllTopicTypes, TypeNames);

// The library of one type, parsed from the IDL text embedded in libpbd_idl (what a recording stores).
template <class T>
const pbd::idl::Type& library_type(TypeLibrary& lib) {
  const char* text = pbd::idl::idl_text(pbd::TopicTraits<T>::type_name);
  EXPECT_NE(text, nullptr);
  lib.parse_string(text ? text : "", pbd::TopicTraits<T>::type_name);
  return lib.at(pbd::TopicTraits<T>::type_name);
}

TYPED_TEST(TopicType, TraitsMatchGeneratedTypeAndIdl) {
  using T = TypeParam;
  if constexpr (std::is_void_v<T>) return;
  else {
    using Tr = pbd::TopicTraits<T>;
    static_assert(pbd::is_topic_type<T>::value);
    typename Tr::PubSubType pst;
    EXPECT_EQ(Tr::keyed, pst.m_isGetKeyDefined) << Tr::type_name;
    EXPECT_STREQ(pst.getName(), Tr::type_name);
    TypeLibrary lib;
    const auto& t = library_type<T>(lib);
    EXPECT_EQ(t.keyed(), Tr::keyed);
    ASSERT_FALSE(t.members.empty());
    EXPECT_EQ(t.members[0].name, "schema_version");
    std::string cname = std::string(Tr::type_name) + "_SCHEMA_VERSION";
    const auto* c = lib.find_constant(cname);
    ASSERT_NE(c, nullptr) << cname;
    EXPECT_EQ(c->i, Tr::schema_version);
    const auto* e = pbd::idl::find_type(Tr::type_name);
    ASSERT_NE(e, nullptr);
    EXPECT_EQ(e->keyed, Tr::keyed);
    EXPECT_EQ(e->schema_version, Tr::schema_version);
    EXPECT_STREQ(e->idl_file, Tr::idl_file);
    // every member carries a comment (units / meaning), recursively for nested structs
    std::vector<const pbd::idl::Type*> todo{&t};
    while (!todo.empty()) {
      const auto* s = todo.back();
      todo.pop_back();
      for (const auto& m : s->members) {
        EXPECT_FALSE(m.comment.empty()) << s->name << "." << m.name << " has no comment";
        const auto* el = &m.type->resolved();
        while (el->kind == pbd::idl::Kind::Sequence || el->kind == pbd::idl::Kind::Array) el = &el->element->resolved();
        if (el->kind == pbd::idl::Kind::Struct) todo.push_back(el);
      }
    }
  }
}

TYPED_TEST(TopicType, CdrRoundTripAgreesWithIntrospection) {
  using T = TypeParam;
  if constexpr (std::is_void_v<T>) return;
  else {
    TypeLibrary lib;
    const auto& t = library_type<T>(lib);
    for (uint64_t start : {0u, 17u, 400u}) {
      uint64_t seed = start;
      Value v = pbd::idl::test::fill(t, seed);
      for (bool le : {true, false}) {
        std::vector<uint8_t> bytes = pbd::idl::encode(t, v, le);
        T sample;
        ASSERT_TRUE(pst_deserialize(bytes, sample)) << "seed " << start << (le ? " LE" : " BE");
        std::vector<uint8_t> again = pst_serialize(sample);
        if (le) {
          EXPECT_EQ(again, bytes) << "Fast CDR writes other bytes than the introspection encoder";
        }
        Value back = pbd::idl::decode(t, again, {true});
        std::string where;
        EXPECT_TRUE(pbd::idl::test::same(v, back, where)) << where;
        // generated round trip: deserialize what it serialized, compare the objects
        T copy;
        ASSERT_TRUE(pst_deserialize(again, copy));
        EXPECT_TRUE(copy == sample);
      }
    }
  }
}

TYPED_TEST(TopicType, TruncatedOrCorruptPayloadsThrowNeverCrash) {
  using T = TypeParam;
  if constexpr (std::is_void_v<T>) return;
  else {
    TypeLibrary lib;
    const auto& t = library_type<T>(lib);
    uint64_t seed = 3;
    std::vector<uint8_t> bytes = pbd::idl::encode(t, pbd::idl::test::fill(t, seed));
    for (size_t n = 0; n < bytes.size(); ++n) {
      EXPECT_THROW(pbd::idl::decode(t, bytes.data(), n), pbd::idl::Error) << "prefix " << n;
    }
    try {
      pbd::idl::decode(t, bytes.data(), bytes.size() - 1);
      FAIL();
    } catch (const pbd::idl::Error& e) {
      EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("byte "), std::string::npos) << e.what();
    }
    std::mt19937 rng(42);
    for (int k = 0; k < 300; ++k) {
      std::vector<uint8_t> bad = bytes;
      for (int f = 0; f < 3; ++f) bad[4 + rng() % (bad.size() - 4)] = static_cast<uint8_t>(rng());
      try {
        pbd::idl::decode(t, bad);
      } catch (const pbd::idl::Error&) {
      }
    }
  }
}

TEST(IdlText, ListsEveryTopicTypeOnce) {
  std::vector<std::string> expected;
#define PBD_TEST_NAME(Name) expected.push_back("pbd::msg::" #Name);
  PBD_IDL_FOR_EACH_TOPIC_TYPE(PBD_TEST_NAME)
#undef PBD_TEST_NAME
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(pbd::idl::type_names(), expected);
  EXPECT_EQ(expected.size(), 29u);   // 18 + RelayHold (Execution.idl) + SafetyControl (Sensing.idl) + RobotControl (Robot.idl) + ComponentHeartbeat (System.idl) + ExampleEvent + SimHand, SimGroundTruth (Simulation.idl) + ExecutorControl + LaunchEnd (System.idl) + RecordingControl, RecordingStatus (Recording.idl)
  EXPECT_NE(pbd::idl::idl_text("pbd/msg/RobotState"), nullptr);
  EXPECT_EQ(pbd::idl::idl_text("pbd::msg::NoSuchType"), nullptr);
  EXPECT_EQ(std::string(pbd::idl::idl_text("pbd::msg::RobotState")).find("#include"), std::string::npos);
}

TEST(IdlText, SourceFilesParseToTheSameTopicTypes) {
  TypeLibrary lib;
  for (const char* f : {"Common.idl", "Robot.idl", "Demonstration.idl", "Training.idl", "Execution.idl",
                        "Sensing.idl", "Example.idl", "System.idl", "Simulation.idl", "Recording.idl"})
    lib.parse_file(std::string(PBD_IDL_SOURCE_DIR) + "/" + f);
  std::vector<std::string> topics;
  for (const auto& n : lib.struct_names()) {
    const auto* t = lib.find(n);
    if (t->find_member("schema_version")) topics.push_back(n);
  }
  std::sort(topics.begin(), topics.end());
  EXPECT_EQ(topics, pbd::idl::type_names());
}

// ---- hand-filled samples: the decoder's view of the C++ fields ------------------------------------

template <class T>
Value decode_sample(TypeLibrary& lib, T& sample) {
  const auto& t = library_type<T>(lib);
  return pbd::idl::decode(t, pst_serialize(sample), {true});
}

TEST(FilledSamples, RobotState) {
  pbd::msg::RobotState s;
  s.schema_version(pbd::msg::RobotState_SCHEMA_VERSION);
  s.robot_id("ur10-left");
  s.seq(123456789012ULL);
  s.controller_time_s(41.5);
  s.stamp_ns(1700000000123456789LL);
  s.tcp_pose().position().x(-0.688);
  s.tcp_pose().position().y(-0.163941);
  s.tcp_pose().position().z(0.6471);
  s.tcp_pose().rotation().x(1.5707963267948966);
  s.tcp_twist().angular().z(-0.25);
  s.q({0.0, -1.5707963267948966, 1.5707963267948966, -1.5707963267948966, -1.5707963267948966, 0.0});
  s.qd()[5] = 0.125;
  s.tcp_force()[2] = -9.81;
  s.robot_mode(pbd::msg::ROBOT_MODE_RUNNING);
  s.safety_mode(pbd::msg::SAFETY_MODE_PROTECTIVE_STOP);
  s.runtime_state(pbd::msg::RUNTIME_STATE_PLAYING);
  s.speed_scaling(0.75);
  s.target_speed_fraction(0.5);
  s.freedrive(true);
  s.controller_major(5);
  s.tcp_offset().position().z(0.15);   // v2
  s.payload_mass(2.5);
  s.payload_cog().y(0.01);
  TypeLibrary lib;
  Value v = decode_sample(lib, s);
  EXPECT_EQ(v["schema_version"].as_uint(), 2u);
  EXPECT_EQ(v["tcp_offset"]["position"]["z"].as_double(), 0.15);
  EXPECT_EQ(v["payload_mass"].as_double(), 2.5);
  EXPECT_EQ(v["payload_cog"]["y"].as_double(), 0.01);
  EXPECT_EQ(v["robot_id"].as_string(), "ur10-left");
  EXPECT_EQ(v["seq"].as_uint(), 123456789012ULL);
  EXPECT_EQ(v["controller_time_s"].as_double(), 41.5);
  EXPECT_EQ(v["stamp_ns"].as_int(), 1700000000123456789LL);
  EXPECT_EQ(v["tcp_pose"]["position"]["x"].as_double(), -0.688);
  EXPECT_EQ(v["tcp_pose"]["position"]["y"].as_double(), -0.163941);
  EXPECT_EQ(v["tcp_pose"]["position"]["z"].as_double(), 0.6471);
  EXPECT_EQ(v["tcp_pose"]["rotation"]["x"].as_double(), 1.5707963267948966);
  EXPECT_EQ(v["tcp_twist"]["angular"]["z"].as_double(), -0.25);
  ASSERT_EQ(v["q"].size(), 6u);
  EXPECT_EQ(v["q"][1].as_double(), -1.5707963267948966);
  EXPECT_EQ(v["qd"][5].as_double(), 0.125);
  EXPECT_EQ(v["tcp_force"][2].as_double(), -9.81);
  EXPECT_EQ(v["robot_mode"].as_int(), 7);
  EXPECT_EQ(v["safety_mode"].as_int(), 3);
  EXPECT_EQ(v["runtime_state"].as_uint(), 2u);
  EXPECT_EQ(v["speed_scaling"].as_double(), 0.75);
  EXPECT_TRUE(v["freedrive"].b);
  EXPECT_FALSE(v["protective_stop"].b);
  EXPECT_EQ(v["controller_major"].as_uint(), 5u);
  std::string text = pbd::idl::to_text(v);
  EXPECT_NE(text.find("robot_id: \"ur10-left\"\n"), std::string::npos) << text;
  EXPECT_NE(text.find("tcp_pose:\n  position:\n    x: -0.688\n"), std::string::npos) << text;
  EXPECT_NE(text.find("q: [0.0, -1.5707963267948966, 1.5707963267948966"), std::string::npos) << text;
  // a real RTDE-sized sample
  EXPECT_GT(pst_serialize(s).size(), 500u);
}

TEST(FilledSamples, ExampleSampleAbbreviatesLongSequences) {
  pbd::msg::ExampleSample s;
  s.schema_version(pbd::msg::ExampleSample_SCHEMA_VERSION);
  s.source("src-1");
  s.seq(42);
  s.stamp_ns(-5);
  s.values({0.5, 1.5, 2.5});
  std::vector<uint8_t> payload(1000);
  for (size_t k = 0; k < payload.size(); ++k) payload[k] = static_cast<uint8_t>(k * 3);
  s.payload(payload);
  TypeLibrary lib;
  const auto& t = library_type<pbd::msg::ExampleSample>(lib);
  std::vector<uint8_t> bytes = pst_serialize(s);
  pbd::idl::TextOptions opt;
  opt.max_items = 4;
  std::string text = pbd::idl::decode_to_text(t, bytes.data(), bytes.size(), opt);
  EXPECT_EQ(text,
            "schema_version: 1\n"
            "source: \"src-1\"\n"
            "seq: 42\n"
            "stamp_ns: -5\n"
            "values: [0.5, 1.5, 2.5]\n"
            "payload: [0, 3, 6, 9, ... (996 more, 1000 total)]\n");
  Value v = pbd::idl::decode(t, bytes);
  ASSERT_EQ(v["payload"].count, 1000u);
  EXPECT_EQ(v["payload"][999].as_uint(), static_cast<uint8_t>(999 * 3));
}

TEST(FilledSamples, ComponentStatusEnumAndCounters) {
  pbd::msg::ComponentStatus s;
  s.schema_version(pbd::msg::ComponentStatus_SCHEMA_VERSION);
  s.name("executor");
  s.component_type("ds_policy_executor");
  s.process("control");
  s.machine("robot-pc");
  s.pid(4242);
  s.state(pbd::msg::LIFECYCLE_ERROR);
  s.reason("model `angle` not found");
  s.samples_in(10);
  s.writes_refused(3);
  TypeLibrary lib;
  Value v = decode_sample(lib, s);
  EXPECT_EQ(v["name"].as_string(), "executor");
  EXPECT_EQ(v["pid"].as_int(), 4242);
  EXPECT_EQ(v["state"].as_string(), "LIFECYCLE_ERROR");
  EXPECT_EQ(v["state"].as_int(), 3);
  EXPECT_EQ(v["reason"].as_string(), "model `angle` not found");
  EXPECT_EQ(v["samples_in"].as_uint(), 10u);
  EXPECT_EQ(v["writes_refused"].as_uint(), 3u);
  EXPECT_NE(pbd::idl::to_text(v).find("state: LIFECYCLE_ERROR\n"), std::string::npos);
}

TEST(FilledSamples, DsModelNestedStructAndMatrices) {
  pbd::msg::DsModel m;
  m.schema_version(pbd::msg::DsModel_SCHEMA_VERSION);
  m.name("angle");
  m.dim(2);
  m.k(2);
  m.priors({0.25, 0.75});
  m.a_matrices({-1, 0, 0, -1, -2, 0.5, -0.5, -2});
  m.p_matrix({1, 0, 0, 1});
  m.objective(pbd::msg::OBJECTIVE_MSE);
  m.fit().mse(0.0125);
  m.fit().converged(true);
  m.stability_margin(1.0);
  TypeLibrary lib;
  Value v = decode_sample(lib, m);
  EXPECT_EQ(v["name"].as_string(), "angle");
  EXPECT_EQ(v["k"].as_uint(), 2u);
  EXPECT_EQ(v["priors"][1].as_double(), 0.75);
  EXPECT_EQ(v["a_matrices"].count, 8u);
  EXPECT_EQ(v["a_matrices"][5].as_double(), 0.5);
  EXPECT_EQ(v["objective"].as_string(), "OBJECTIVE_MSE");
  EXPECT_EQ(v["fit"]["mse"].as_double(), 0.0125);
  EXPECT_TRUE(v["fit"]["converged"].b);
  EXPECT_EQ(v["covariances"].count, 0u);
}

TEST(FilledSamples, FullDepthFrameDecodesAndKeepsAPrefix) {
  pbd::msg::DepthFrame f;
  f.schema_version(pbd::msg::DepthFrame_SCHEMA_VERSION);
  f.camera_id("kinect0");
  f.width(pbd::msg::DEPTH_WIDTH);
  f.height(pbd::msg::DEPTH_HEIGHT);
  f.intrinsics().fx(594.21);
  f.intrinsics().cy(242.7);
  std::vector<uint16_t> d(640 * 480);
  for (size_t k = 0; k < d.size(); ++k) d[k] = static_cast<uint16_t>(k % 2048);
  f.depth(d);
  TypeLibrary lib;
  const auto& t = library_type<pbd::msg::DepthFrame>(lib);
  std::vector<uint8_t> bytes = pst_serialize(f);
  EXPECT_GT(bytes.size(), 614400u);
  pbd::idl::DecodeOptions opt;
  opt.keep_items = 8;
  Value v = pbd::idl::decode(t, bytes, opt);
  EXPECT_EQ(v["depth"].count, 307200u);
  EXPECT_EQ(v["depth"].items.size(), 8u);
  EXPECT_EQ(v["depth"][7].as_uint(), 7u);
  EXPECT_EQ(v["intrinsics"]["fx"].as_double(), 594.21);
  Value all = pbd::idl::decode(t, bytes);
  EXPECT_EQ(all["depth"][2047 + 5].as_uint(), 4u);
}

TEST(FilledSamples, BigEndianFromFastCdr) {
  pbd::msg::TwistCommand c;
  c.schema_version(1);
  c.robot_id("ur10");
  c.stamp_ns(99);
  c.twist().linear().x(0.05);
  c.acceleration(0.5);
  c.horizon_s(0.1);
  c.source("executor");
  std::vector<char> buf(4096);
  eprosima::fastcdr::FastBuffer fb(buf.data(), buf.size());
  eprosima::fastcdr::Cdr ser(fb, eprosima::fastcdr::Cdr::BIG_ENDIANNESS, eprosima::fastcdr::Cdr::DDS_CDR);
  ser.serialize_encapsulation();
  c.serialize(ser);
  std::vector<uint8_t> bytes(buf.begin(), buf.begin() + static_cast<long>(ser.getSerializedDataLength()));
  EXPECT_EQ(bytes[1], 0x00);
  TypeLibrary lib;
  const auto& t = library_type<pbd::msg::TwistCommand>(lib);
  Value v = pbd::idl::decode(t, bytes, {true});
  EXPECT_EQ(v["robot_id"].as_string(), "ur10");
  EXPECT_EQ(v["stamp_ns"].as_int(), 99);
  EXPECT_EQ(v["twist"]["linear"]["x"].as_double(), 0.05);
  EXPECT_EQ(v["horizon_s"].as_double(), 0.1);
  EXPECT_EQ(v["source"].as_string(), "executor");
}

}  // namespace
