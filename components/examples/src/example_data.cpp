// pbd examples — deterministic example sample content.
#include <pbd/examples/example_data.hpp>

#include <cstdio>
#include <cstring>

namespace pbd::examples {

uint64_t example_mix(uint64_t seed, uint64_t seq, uint64_t index) {
  uint64_t z = seed * 0x9E3779B97F4A7C15ull + seq * 0xD1B54A32D192ED03ull + index * 0x8CB92BA72F3D8DD7ull + 1;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double example_value(uint64_t seed, uint64_t seq, size_t k) {
  return static_cast<double>(example_mix(seed, seq, k) >> 11) * 0x1.0p-53;
}

uint8_t example_payload_byte(uint64_t seed, uint64_t seq, size_t j) {
  return static_cast<uint8_t>(example_mix(seed, seq, 1000 + j / 8) >> (8 * (j % 8)));
}

void fill_example_sample(pbd::msg::ExampleSample& s, const std::string& source, uint64_t seed, uint64_t seq,
                         size_t payload_bytes, int64_t stamp_ns) {
  s.schema_version(pbd::msg::ExampleSample_SCHEMA_VERSION);
  if (s.source() != source) {
    s.source(source);
  }
  s.seq(seq);
  s.stamp_ns(stamp_ns);
  auto& v = s.values();
  v.resize(kExampleValues);
  for (size_t k = 0; k < kExampleValues; ++k) {
    v[k] = example_value(seed, seq, k);
  }
  auto& p = s.payload();
  p.resize(payload_bytes);
  for (size_t j = 0; j < payload_bytes; j += 8) {
    const uint64_t m = example_mix(seed, seq, 1000 + j / 8);
    for (size_t b = 0; b < 8 && j + b < payload_bytes; ++b) {
      p[j + b] = static_cast<uint8_t>(m >> (8 * b));
    }
  }
}

std::string check_example_sample(const pbd::msg::ExampleSample& s, uint64_t seed) {
  char buf[160];
  const uint64_t seq = s.seq();
  if (s.values().size() != kExampleValues) {
    std::snprintf(buf, sizeof buf, "seq %llu: %zu values, expected %zu", static_cast<unsigned long long>(seq),
                  s.values().size(), kExampleValues);
    return buf;
  }
  for (size_t k = 0; k < kExampleValues; ++k) {
    const double want = example_value(seed, seq, k);
    if (s.values()[k] != want) {
      std::snprintf(buf, sizeof buf, "seq %llu: values[%zu] is %.17g, expected %.17g (seed %llu)",
                    static_cast<unsigned long long>(seq), k, s.values()[k], want,
                    static_cast<unsigned long long>(seed));
      return buf;
    }
  }
  const auto& p = s.payload();
  for (size_t j = 0; j < p.size(); ++j) {
    if (p[j] != example_payload_byte(seed, seq, j)) {
      std::snprintf(buf, sizeof buf, "seq %llu: payload[%zu] is %u, expected %u", static_cast<unsigned long long>(seq),
                    j, static_cast<unsigned>(p[j]), static_cast<unsigned>(example_payload_byte(seed, seq, j)));
      return buf;
    }
  }
  return {};
}

namespace {

constexpr uint64_t kFnvOffset = 0xcbf29ce484222325ull;
constexpr uint64_t kFnvPrime = 0x100000001b3ull;

inline uint64_t fnv_u64(uint64_t h, uint64_t v) {
  for (int b = 0; b < 8; ++b) {
    h ^= (v >> (8 * b)) & 0xffu;
    h *= kFnvPrime;
  }
  return h;
}

inline uint64_t finalise(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace

uint64_t example_sample_digest(const pbd::msg::ExampleSample& s) {
  uint64_t h = fnv_u64(kFnvOffset, s.seq());
  h = fnv_u64(h, static_cast<uint64_t>(s.values().size()));
  for (double v : s.values()) {
    uint64_t bits = 0;
    static_assert(sizeof bits == sizeof v, "IEEE-754 double expected");
    std::memcpy(&bits, &v, sizeof bits);
    h = fnv_u64(h, bits);
  }
  const auto& p = s.payload();
  h = fnv_u64(h, static_cast<uint64_t>(p.size()));
  for (uint8_t byte : p) {
    h ^= byte;
    h *= kFnvPrime;
  }
  return finalise(h);
}

uint64_t expected_example_digest(uint64_t seed, uint64_t count, size_t payload_bytes) {
  pbd::msg::ExampleSample s;
  ExampleDigest d;
  for (uint64_t seq = 0; seq < count; ++seq) {
    fill_example_sample(s, "", seed, seq, payload_bytes, 0);
    d.add(s);
  }
  return d.value();
}

std::string digest_hex(uint64_t digest) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%016llx", static_cast<unsigned long long>(digest));
  return buf;
}

}  // namespace pbd::examples
