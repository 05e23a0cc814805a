// Large samples (a 640x480 uint16 DepthFrame, 614 KB): the participant settings a composition can set
// (dds.transport: shared-memory segment, socket buffers, asynchronous publishing through a flow
// controller) reach the participant, and with them a reliable stream of frames arrives complete, every
// frame's bytes equal (one process, two participants).
#include <pbd/composition_loader.hpp>
#include <pbd/raw.hpp>
#include <pbd/runtime.hpp>
#include <pbd/topic_traits.hpp>

#include <fastdds/rtps/flowcontrol/FlowControllerDescriptor.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>

#include <gtest/gtest.h>

#include <cstring>
#include <map>
#include <thread>

namespace pbd::test {
namespace {

using namespace std::chrono_literals;

Composition large(int domain) {
  return load_composition_text("dds:\n  domain: " + std::to_string(domain) + R"(
  lease_announcement_s: 0.2
  transport:
    shm_segment_bytes: 16777216
    socket_buffer_bytes: 4194304
    async_publishing: { bytes_per_period: 67108864, period_ms: 10 }
processes:
  - name: p
    components: [{ type: example_source }]
)",
                               "large.yaml");
}

uint64_t digest(const std::vector<uint8_t>& b) {   // FNV-1a
  uint64_t h = 1469598103934665603ull;
  for (uint8_t x : b) h = (h ^ x) * 1099511628211ull;
  return h;
}

TEST(LargeFrames, TransportSettingsReachTheParticipant) {
  const Composition c = large(70);
  EXPECT_EQ(c.dds.transport.shm_segment_bytes, 16777216);
  EXPECT_EQ(c.dds.transport.socket_buffer_bytes, 4194304);
  EXPECT_TRUE(c.dds.transport.async_publishing);
  EXPECT_EQ(c.dds.transport.flow_bytes_per_period, 67108864);
  EXPECT_EQ(c.dds.transport.flow_period_ms, 10);
  const auto q = make_participant_qos(c, "localhost");
  EXPECT_FALSE(q.transport().use_builtin_transports);
  ASSERT_EQ(q.transport().user_transports.size(), 2u);
  auto shm = std::dynamic_pointer_cast<eprosima::fastdds::rtps::SharedMemTransportDescriptor>(q.transport().user_transports[0]);
  auto udp = std::dynamic_pointer_cast<eprosima::fastdds::rtps::UDPv4TransportDescriptor>(q.transport().user_transports[1]);
  ASSERT_TRUE(shm && udp);
  EXPECT_EQ(shm->segment_size(), 16777216u);
  EXPECT_EQ(udp->sendBufferSize, 4194304u);
  EXPECT_EQ(udp->receiveBufferSize, 4194304u);
  ASSERT_EQ(q.flow_controllers().size(), 1u);
  EXPECT_STREQ(q.flow_controllers()[0]->name, flow_controller_name());
  EXPECT_EQ(q.flow_controllers()[0]->max_bytes_per_period, 67108864);
  // Bad values name the key.
  try {
    load_composition_text("dds: { transport: { shm_segment_bytes: 12, socket_buffer: 1 } }\nprocesses:\n"
                          "  - { name: p, components: [{ type: example_source }] }\n",
                          "bad.yaml");
    FAIL() << "accepted";
  } catch (const CompositionError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("bad.yaml:1:"), std::string::npos) << w;
    EXPECT_NE(w.find("key `dds.transport.shm_segment_bytes`: value 12 is below the minimum 65536"), std::string::npos) << w;
    EXPECT_NE(w.find("unknown key `socket_buffer`"), std::string::npos) << w;
  }
}

TEST(LargeFrames, ReliableDepthFramesArriveCompleteWithEqualDigests) {
  const Composition c = large(71);
  raw::Domain from(c, "localhost", "depth-camera");
  raw::Domain to(c, "localhost", "depth-consumer");
  raw::Qos q;
  q.reliable = true;
  auto w = from.writer("kinect/depth", TopicTraits<msg::DepthFrame>::type_name, true, q, 30);
  auto r = to.reader("kinect/depth", TopicTraits<msg::DepthFrame>::type_name, true, q, 30);
  ASSERT_TRUE(w->wait_matched(1, 10s));
  TopicTraits<msg::DepthFrame>::PubSubType ts;
  msg::DepthFrame f;
  f.schema_version(TopicTraits<msg::DepthFrame>::schema_version);
  f.camera_id("kinect");
  f.width(640);
  f.height(480);
  std::map<uint64_t, uint64_t> sent;   // digest by frame index
  const int frames = 30;
  std::vector<uint8_t> last;
  for (int i = 0; i < frames; ++i) {
    std::vector<uint16_t> depth(640 * 480);
    for (size_t k = 0; k < depth.size(); ++k) depth[k] = static_cast<uint16_t>((k * 7 + static_cast<size_t>(i) * 131) & 0xffff);
    f.depth(std::move(depth));
    f.seq(static_cast<uint64_t>(i));
    eprosima::fastrtps::rtps::SerializedPayload_t pl(ts.getSerializedSizeProvider(&f)());
    ASSERT_TRUE(ts.serialize(&f, &pl));
    raw::Sample s;
    s.cdr.assign(pl.data, pl.data + pl.length);
    ASSERT_GT(s.cdr.size(), 614400u);
    eprosima::fastrtps::rtps::InstanceHandle_t h;
    ASSERT_TRUE(ts.getKey(&f, &h, false));
    std::memcpy(s.key.data(), h.value, 16);
    s.has_key = true;
    sent[static_cast<uint64_t>(i)] = digest(s.cdr);
    std::string err;
    ASSERT_TRUE(w->write(s, &err)) << err;
    std::this_thread::sleep_for(33ms);   // 30 Hz
  }
  std::map<uint64_t, uint64_t> got;
  const auto end = std::chrono::steady_clock::now() + 20s;
  raw::Sample s;
  while (got.size() < sent.size() && std::chrono::steady_clock::now() < end) {
    if (r->wait(100ms)) {
      while (r->take(s)) {
        if (s.kind != raw::Sample::Kind::Data) continue;
        eprosima::fastrtps::rtps::SerializedPayload_t pl(static_cast<uint32_t>(s.cdr.size()));
        std::memcpy(pl.data, s.cdr.data(), s.cdr.size());
        pl.length = static_cast<uint32_t>(s.cdr.size());
        msg::DepthFrame back;
        ASSERT_TRUE(ts.deserialize(&pl, &back));
        got[back.seq()] = digest(s.cdr);
      }
    }
  }
  EXPECT_EQ(got, sent);   // every frame, every byte
}

}  // namespace
}  // namespace pbd::test
