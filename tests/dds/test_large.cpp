// Large samples (a 640x480 uint16 DepthFrame, 614 KB): the participant settings a composition can set
// (dds.transport: shared-memory segment, socket buffers, asynchronous publishing through a flow
// controller) reach the participant, and with them a reliable stream of frames arrives complete, every
// frame's bytes equal (one process, two participants).
#include <pbd/composition_loader.hpp>
#include <pbd/examples/depth_frame_data.hpp>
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
  // UDP only (no shared memory), also between the processes of one host.
  const Composition u = load_composition_text("dds: { domain: 72, transport: { shared_memory: false } }\nprocesses:\n"
                                              "  - { name: p, components: [{ type: example_source }] }\n",
                                              "udp.yaml");
  EXPECT_FALSE(u.dds.transport.shared_memory);
  const auto uq = make_participant_qos(u, "localhost");
  EXPECT_FALSE(uq.transport().use_builtin_transports);
  ASSERT_EQ(uq.transport().user_transports.size(), 1u);
  EXPECT_TRUE(std::dynamic_pointer_cast<eprosima::fastdds::rtps::UDPv4TransportDescriptor>(uq.transport().user_transports[0]));
  try {
    load_composition_text("dds: { transport: { shared_memory: maybe } }\nprocesses:\n"
                          "  - { name: p, components: [{ type: example_source }] }\n",
                          "bad_shm.yaml");
    FAIL() << "accepted";
  } catch (const CompositionError& e) {
    EXPECT_NE(std::string(e.what()).find("key `dds.transport.shared_memory`: expected true or false"), std::string::npos) << e.what();
  }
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


// The deterministic frame content and the consumer's accounting (DDS-free; depth_frame_data.hpp).
TEST(FrameData, FillCheckAndDigestAgree) {
  using namespace pbd::examples;
  msg::DepthFrame f;
  fill_depth_frame(f, "cam", 9, 5, 640, 480, 123);
  ASSERT_EQ(f.depth().size(), 640u * 480u);
  EXPECT_EQ(f.seq(), 5u);
  EXPECT_EQ(f.camera_id(), "cam");
  EXPECT_EQ(check_depth_frame(f, 9, 640, 480), "");
  const uint64_t d = depth_frame_digest(f);
  EXPECT_EQ(d, expected_depth_frame_digest(9, 5, 640, 480));
  EXPECT_NE(d, expected_depth_frame_digest(9, 6, 640, 480));
  EXPECT_NE(d, expected_depth_frame_digest(10, 5, 640, 480));
  size_t distinct = 0;
  for (size_t i = 1; i < f.depth().size(); ++i) {
    ASSERT_LT(f.depth()[i], msg::DEPTH_NO_READING);
    distinct += f.depth()[i] != f.depth()[i - 1];
  }
  EXPECT_GT(distinct, f.depth().size() / 2);   // not a flat image: a shifted or truncated copy shows
  EXPECT_EQ(expected_depth_stream_digest(9, 2, 640, 480),
            expected_depth_frame_digest(9, 0, 640, 480) + expected_depth_frame_digest(9, 1, 640, 480));
  // One changed pixel: named by index, and the digest changes.
  f.depth()[1234] = static_cast<uint16_t>((f.depth()[1234] + 1) % 2047);
  EXPECT_NE(check_depth_frame(f, 9, 640, 480).find("depth[1234] is "), std::string::npos) << check_depth_frame(f, 9, 640, 480);
  EXPECT_NE(depth_frame_digest(f), d);
  EXPECT_EQ(check_depth_frame(f, 9, 320, 240), "size 640x480, expected 320x240");
  f.depth().resize(10);
  EXPECT_EQ(check_depth_frame(f, 9, 640, 480), "depth has 10 pixels, expected 307200");
  // Refilling reuses the storage.
  fill_depth_frame(f, "cam", 9, 5, 640, 480, 0);
  EXPECT_EQ(check_depth_frame(f, 9, 640, 480), "");
}

TEST(FrameData, TallyCountsMissingGapsDuplicatesCorruptAndLatency) {
  using namespace pbd::examples;
  FrameTally t(10);
  const int64_t ms = 1000000;
  t.add(0, "", 100, 0 * ms, 1 * ms);
  t.add(1, "", 101, 33 * ms, 2 * ms);
  t.add(3, "", 103, 66 * ms, 3 * ms);
  t.add(3, "", 103, 67 * ms, 4 * ms);          // duplicate
  t.add(4, "depth[0] is 1, expected 2", 0, 99 * ms, 5 * ms);   // corrupt
  t.add(7, "", 107, 132 * ms, 6 * ms);
  t.add(12, "", 112, 165 * ms, 100 * ms);      // beyond the expected range
  const FrameTallySummary s = t.summary();
  EXPECT_EQ(s.received, 7u);
  EXPECT_EQ(s.ok, 4u);
  EXPECT_EQ(s.duplicates, 1u);
  EXPECT_EQ(s.corrupt, 1u);
  EXPECT_EQ(s.first_corrupt, "seq 4: depth[0] is 1, expected 2");
  EXPECT_EQ(s.extra, 1u);
  EXPECT_EQ(s.missing, 6u);                    // 2, 4, 5, 6, 8, 9
  EXPECT_EQ(s.gaps, 4u);                       // 2, 4, 5, 6: between the first and the last good seq
  EXPECT_FALSE(s.complete);
  EXPECT_EQ(s.digest, 100u + 101u + 103u + 107u);
  EXPECT_DOUBLE_EQ(s.latency_p50_ms, 4.0);
  EXPECT_DOUBLE_EQ(s.latency_max_ms, 100.0);
  EXPECT_NEAR(s.rate_hz, 6.0 / 0.165, 1e-9);
  const std::string y = frame_report_yaml(s, "sink", 3, 1, 9, 640, 480);
  for (const char* line : {"missing: 6\n", "gaps: 4\n", "lost: 3\n", "dropped: 1\n", "complete: false\n", "ok: 4\n"}) {
    EXPECT_NE(y.find(line), std::string::npos) << line << "\n" << y;
  }
  // A complete stream, in any order.
  FrameTally c(3);
  for (uint64_t q : {2u, 0u, 1u}) c.add(q, "", q, 0, 0);
  EXPECT_TRUE(c.summary().complete);
  EXPECT_EQ(c.summary().missing, 0u);
  EXPECT_EQ(c.summary().gaps, 0u);
  // Without an expected count: missing counts the seqs below the highest one received.
  FrameTally u;
  u.add(1, "", 1, 0, 0);
  u.add(4, "", 4, 0, 0);
  EXPECT_EQ(u.summary().missing, 3u);          // 0, 2, 3
  EXPECT_EQ(u.summary().gaps, 2u);             // 2, 3
  u.add(uint64_t{1} << 62, "", 9, 0, 0);      // an absurd seq (a foreign writer) is counted, never allocated for
  EXPECT_EQ(u.summary().extra, 1u);
  EXPECT_EQ(u.summary().missing, 3u);
}

}  // namespace
}  // namespace pbd::test
