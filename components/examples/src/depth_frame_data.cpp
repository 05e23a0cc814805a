// pbd examples — deterministic depth frames and their accounting (see depth_frame_data.hpp).
#include <pbd/examples/depth_frame_data.hpp>
#include <pbd/examples/example_data.hpp>

#include <pbd/topic_traits.hpp>

#include <algorithm>
#include <cstdio>
#include <sstream>

namespace pbd::examples {
namespace {

constexpr uint64_t kFnvOffset = 1469598103934665603ull;
constexpr uint64_t kFnvPrime = 1099511628211ull;

uint64_t finalise(uint64_t h) {   // splitmix64 finaliser
  h ^= h >> 30;
  h *= 0xbf58476d1ce4e5b9ull;
  h ^= h >> 27;
  h *= 0x94d049bb133111ebull;
  return h ^ (h >> 31);
}

struct Pattern {   // pixel i = ((a + i·b) >> 40) mod 2047: cheap, and different for every (seed, seq)
  uint64_t a, b;
  Pattern(uint64_t seed, uint64_t seq) : a(example_mix(seed, seq, 0)), b(example_mix(seed, seq, 1) | 1u) {}
  uint16_t at(uint32_t i) const { return static_cast<uint16_t>(((a + i * b) >> 40) % 2047u); }
};

uint64_t head(uint64_t seq, uint32_t width, uint32_t height) {
  uint64_t h = kFnvOffset;
  for (int k = 0; k < 8; ++k) h = (h ^ ((seq >> (8 * k)) & 0xffu)) * kFnvPrime;
  for (uint32_t v : {width, height}) {
    for (int k = 0; k < 4; ++k) h = (h ^ ((v >> (8 * k)) & 0xffu)) * kFnvPrime;
  }
  return h;
}

inline uint64_t mix_pixel(uint64_t h, uint16_t v) {
  h = (h ^ (v & 0xffu)) * kFnvPrime;
  return (h ^ (v >> 8)) * kFnvPrime;
}

}  // namespace

uint16_t depth_pixel(uint64_t seed, uint64_t seq, uint32_t index) { return Pattern(seed, seq).at(index); }

void fill_depth_frame(pbd::msg::DepthFrame& f, const std::string& camera_id, uint64_t seed, uint64_t seq,
                      uint32_t width, uint32_t height, int64_t stamp_ns) {
  f.schema_version(pbd::TopicTraits<pbd::msg::DepthFrame>::schema_version);
  if (f.camera_id() != camera_id) f.camera_id(camera_id);
  f.seq(seq);
  f.stamp_ns(stamp_ns);
  f.device_timestamp(static_cast<uint32_t>(seq * 1000u));
  f.width(width);
  f.height(height);
  if (f.frame() != "kinect_depth") f.frame("kinect_depth");
  // Kinect v1 depth intrinsics at 640x480, scaled to the frame size.
  const double sx = width / 640.0, sy = height / 480.0;
  f.intrinsics().fx(594.21 * sx);
  f.intrinsics().fy(591.04 * sy);
  f.intrinsics().cx(339.5 * sx);
  f.intrinsics().cy(242.7 * sy);
  auto& d = f.depth();
  const size_t n = static_cast<size_t>(width) * height;
  d.resize(n);
  const Pattern p(seed, seq);
  for (size_t i = 0; i < n; ++i) d[i] = p.at(static_cast<uint32_t>(i));
}

std::string check_depth_frame(const pbd::msg::DepthFrame& f, uint64_t seed, uint32_t width, uint32_t height) {
  if (f.width() != width || f.height() != height) {
    return "size " + std::to_string(f.width()) + "x" + std::to_string(f.height()) + ", expected " +
           std::to_string(width) + "x" + std::to_string(height);
  }
  const auto& d = f.depth();
  const size_t n = static_cast<size_t>(width) * height;
  if (d.size() != n) {
    return "depth has " + std::to_string(d.size()) + " pixels, expected " + std::to_string(n);
  }
  const Pattern p(seed, f.seq());
  for (size_t i = 0; i < n; ++i) {
    const uint16_t want = p.at(static_cast<uint32_t>(i));
    if (d[i] != want) {
      return "depth[" + std::to_string(i) + "] is " + std::to_string(d[i]) + ", expected " + std::to_string(want);
    }
  }
  return {};
}

uint64_t depth_frame_digest(const pbd::msg::DepthFrame& f) {
  uint64_t h = head(f.seq(), f.width(), f.height());
  for (uint16_t v : f.depth()) h = mix_pixel(h, v);
  return finalise(h);
}

uint64_t expected_depth_frame_digest(uint64_t seed, uint64_t seq, uint32_t width, uint32_t height) {
  uint64_t h = head(seq, width, height);
  const Pattern p(seed, seq);
  const size_t n = static_cast<size_t>(width) * height;
  for (size_t i = 0; i < n; ++i) h = mix_pixel(h, p.at(static_cast<uint32_t>(i)));
  return finalise(h);
}

uint64_t expected_depth_stream_digest(uint64_t seed, uint64_t count, uint32_t width, uint32_t height) {
  uint64_t sum = 0;
  for (uint64_t s = 0; s < count; ++s) sum += expected_depth_frame_digest(seed, s, width, height);
  return sum;
}

// ---------------------------------------------------------------------------------------------------

FrameTally::FrameTally(uint64_t expected) : expected_(expected) {
  s_.expected = expected;
  seen_.assign(static_cast<size_t>(expected), 0);
  latencies_ns_.reserve(std::min(static_cast<size_t>(expected), kMaxLatencies));
}

void FrameTally::add(uint64_t seq, const std::string& content_error, uint64_t digest, int64_t received_ns,
                     int64_t latency_ns) {
  if (s_.received == 0) {
    s_.first_seq = s_.last_seq = seq;
    first_rx_ns_ = received_ns;
  }
  ++s_.received;
  s_.first_seq = std::min(s_.first_seq, seq);
  s_.last_seq = std::max(s_.last_seq, seq);
  last_rx_ns_ = received_ns;
  if (latencies_ns_.size() < kMaxLatencies) latencies_ns_.push_back(latency_ns);
  if (!content_error.empty()) {
    ++s_.corrupt;
    if (s_.first_corrupt.empty()) s_.first_corrupt = "seq " + std::to_string(seq) + ": " + content_error;
    return;
  }
  if ((expected_ > 0 && seq >= expected_) || seq >= kMaxSeq) {   // never sized by an absurd seq
    ++s_.extra;
    return;
  }
  if (seq >= seen_.size()) seen_.resize(static_cast<size_t>(seq) + 1, 0);
  if (seen_[seq]) {
    ++s_.duplicates;
    return;
  }
  seen_[seq] = 1;
  ++s_.ok;
  s_.digest += digest;
}

FrameTallySummary FrameTally::summary() const {
  FrameTallySummary s = s_;
  // Without an expected count: the seqs below the highest good one that never came.
  uint64_t span = 0;
  for (size_t q = seen_.size(); q > 0; --q) {
    if (seen_[q - 1]) {
      span = q;
      break;
    }
  }
  s.missing = expected_ > 0 ? expected_ - s.ok : span - s.ok;
  // Gaps between the lowest and the highest good seq received.
  s.gaps = 0;
  if (s.ok > 0) {
    size_t lo = 0, hi = seen_.size() - 1;
    while (!seen_[lo]) ++lo;
    while (!seen_[hi]) --hi;
    s.gaps = (hi - lo + 1) - s.ok;
  }
  s.complete = expected_ > 0 && s.ok == expected_ && s.corrupt == 0;
  if (!latencies_ns_.empty()) {
    std::vector<int64_t> l = latencies_ns_;
    std::sort(l.begin(), l.end());
    auto pct = [&](double q) {
      const size_t i = std::min(l.size() - 1, static_cast<size_t>(q * static_cast<double>(l.size() - 1) + 0.5));
      return static_cast<double>(l[i]) * 1e-6;
    };
    s.latency_p50_ms = pct(0.5);
    s.latency_p99_ms = pct(0.99);
    s.latency_max_ms = static_cast<double>(l.back()) * 1e-6;
  }
  if (s.received > 1 && last_rx_ns_ > first_rx_ns_) {
    s.rate_hz = static_cast<double>(s.received - 1) / (static_cast<double>(last_rx_ns_ - first_rx_ns_) * 1e-9);
  }
  return s;
}

std::string frame_report_yaml(const FrameTallySummary& s, const std::string& component, uint64_t lost, uint64_t dropped,
                              uint64_t seed, uint32_t width, uint32_t height) {
  auto quote = [](const std::string& x) {
    std::string out = "\"";
    for (char c : x) {
      if (c == '"' || c == '\\') out += '\\';
      out += c;
    }
    return out + "\"";
  };
  std::ostringstream o;
  o << "# depth_frame_sink report\n"
    << "component: " << quote(component) << "\n"
    << "seed: " << seed << "\n"
    << "width: " << width << "\n"
    << "height: " << height << "\n"
    << "expected: " << s.expected << "\n"
    << "received: " << s.received << "\n"
    << "ok: " << s.ok << "\n"
    << "corrupt: " << s.corrupt << "\n"
    << "duplicates: " << s.duplicates << "\n"
    << "extra: " << s.extra << "\n"
    << "# expected seqs never received (expected - ok)\n"
    << "missing: " << s.missing << "\n"
    << "# seqs missing between the first and the last received\n"
    << "gaps: " << s.gaps << "\n"
    << "# the runtime's counters of the input: never reached the reader (DDS SampleLost) / lost to a full queue\n"
    << "lost: " << lost << "\n"
    << "dropped: " << dropped << "\n"
    << "complete: " << (s.complete ? "true" : "false") << "\n"
    << "first_corrupt: " << quote(s.first_corrupt) << "\n"
    << "# sum (mod 2^64) of the digests of the distinct good frames (depth_frame_data.hpp)\n"
    << "digest: \"" << digest_hex(s.digest) << "\"\n"
    << "first_seq: " << s.first_seq << "\n"
    << "last_seq: " << s.last_seq << "\n"
    << "# callback time - source timestamp [ms] (clocks of one host)\n"
    << "latency_p50_ms: " << s.latency_p50_ms << "\n"
    << "latency_p99_ms: " << s.latency_p99_ms << "\n"
    << "latency_max_ms: " << s.latency_max_ms << "\n"
    << "rate_hz: " << s.rate_hz << "\n";
  return o.str();
}

}  // namespace pbd::examples
