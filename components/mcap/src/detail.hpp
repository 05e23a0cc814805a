// Internal: byte-level encoding and bounds-checked decoding of MCAP records, compression codecs.
#pragma once

#include <pbd/mcap/mcap.hpp>

#include <cstring>
#include <memory>

namespace pbd::mcap::detail {

constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};
constexpr size_t kRecordHeader = 9;  // opcode + uint64 length
constexpr size_t kFooterContent = 20;
constexpr size_t kFooterTail = kRecordHeader + kFooterContent + sizeof(kMagic);  // 37 bytes

// ---- encoding (little endian, appended to a byte vector) ----
inline void put_u8(std::vector<uint8_t>& b, uint8_t v) { b.push_back(v); }
inline void put_u16(std::vector<uint8_t>& b, uint16_t v) {
  uint8_t x[2] = {uint8_t(v), uint8_t(v >> 8)};
  b.insert(b.end(), x, x + 2);
}
inline void put_u32(std::vector<uint8_t>& b, uint32_t v) {
  uint8_t x[4];
  for (int i = 0; i < 4; ++i) x[i] = uint8_t(v >> (8 * i));
  b.insert(b.end(), x, x + 4);
}
inline void put_u64(std::vector<uint8_t>& b, uint64_t v) {
  uint8_t x[8];
  for (int i = 0; i < 8; ++i) x[i] = uint8_t(v >> (8 * i));
  b.insert(b.end(), x, x + 8);
}
inline void put_bytes(std::vector<uint8_t>& b, const void* p, size_t n) {
  if (n) b.insert(b.end(), static_cast<const uint8_t*>(p), static_cast<const uint8_t*>(p) + n);
}
inline void put_str(std::vector<uint8_t>& b, const std::string& s) {
  put_u32(b, uint32_t(s.size()));
  put_bytes(b, s.data(), s.size());
}
void put_kv(std::vector<uint8_t>& b, const KeyValues& m);
void put_u16_u64_map(std::vector<uint8_t>& b, const std::map<uint16_t, uint64_t>& m);
inline void store_u64(uint8_t* p, uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = uint8_t(v >> (8 * i));
}
inline uint64_t load_u64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
inline uint32_t load_u32(const uint8_t* p) { return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24; }
inline uint16_t load_u16(const uint8_t* p) { return uint16_t(p[0] | p[1] << 8); }

// ---- record bodies (content only, without opcode/length) ----
void encode_schema(std::vector<uint8_t>& b, const Schema& s);
void encode_channel(std::vector<uint8_t>& b, const Channel& c);
void encode_attachment(std::vector<uint8_t>& b, const Attachment& a);  // crc included
void encode_metadata(std::vector<uint8_t>& b, const Metadata& m);
void encode_chunk_index(std::vector<uint8_t>& b, const ChunkIndex& c);
void encode_attachment_index(std::vector<uint8_t>& b, const AttachmentIndex& a);
void encode_metadata_index(std::vector<uint8_t>& b, const MetadataIndex& m);
void encode_statistics(std::vector<uint8_t>& b, const Statistics& s);

// ---- decoding: a bounds-checked view of one record's content ----
// `base` is the file offset of the record's first byte (its opcode), `where` an optional location suffix for
// records inside chunks. Every read past the end throws Error naming the field.
class Cursor {
 public:
  Cursor(const uint8_t* p, uint64_t n, uint64_t base, int op, const char* where = nullptr)
      : p_(p), n_(n), base_(base), op_(op), where_(where) {}
  uint8_t u8(const char* field) { need(1, field); return p_[pos_++]; }
  uint16_t u16(const char* field) { need(2, field); uint16_t v = load_u16(p_ + pos_); pos_ += 2; return v; }
  uint32_t u32(const char* field) { need(4, field); uint32_t v = load_u32(p_ + pos_); pos_ += 4; return v; }
  uint64_t u64(const char* field) { need(8, field); uint64_t v = load_u64(p_ + pos_); pos_ += 8; return v; }
  std::string str(const char* field);
  // A uint32- or uint64-length-prefixed byte run: returns a pointer into the record (no copy).
  const uint8_t* bytes32(const char* field, uint64_t& len);
  const uint8_t* bytes64(const char* field, uint64_t& len);
  const uint8_t* rest(uint64_t& len) { len = n_ - pos_; const uint8_t* r = p_ + pos_; pos_ = n_; return r; }
  KeyValues kv(const char* field);
  std::map<uint16_t, uint64_t> u16_u64_map(const char* field);
  uint64_t pos() const { return pos_; }
  uint64_t left() const { return n_ - pos_; }
  [[noreturn]] void fail(const std::string& what) const;
  void need(uint64_t k, const char* field) const {
    if (k > n_ - pos_) fail_short(k, field);
  }

 private:
  [[noreturn]] void fail_short(uint64_t k, const char* field) const;
  const uint8_t* p_;
  uint64_t n_, pos_ = 0, base_;
  int op_;
  const char* where_;
};

Schema decode_schema(Cursor& c);
Channel decode_channel(Cursor& c);
Attachment decode_attachment(Cursor& c, bool verify_crc, const uint8_t* record_content);
Metadata decode_metadata(Cursor& c);
ChunkIndex decode_chunk_index(Cursor& c);
AttachmentIndex decode_attachment_index(Cursor& c);
MetadataIndex decode_metadata_index(Cursor& c);
Statistics decode_statistics(Cursor& c);
SummaryOffset decode_summary_offset(Cursor& c);

// A message record's fixed part, decoded without allocation.
void decode_message(Cursor& c, MessageView& m);

struct ChunkHeader {
  uint64_t start_time = 0, end_time = 0, uncompressed_size = 0;
  uint32_t uncompressed_crc = 0;
  std::string compression;
  const uint8_t* records = nullptr;
  uint64_t records_size = 0;
};
ChunkHeader decode_chunk(Cursor& c);

// A grow-only byte buffer that does not zero-fill.
struct Buffer {
  std::unique_ptr<uint8_t[]> p;
  size_t cap = 0, size = 0;
  uint8_t* reserve(size_t n) {
    if (n > cap) { p.reset(new uint8_t[n]); cap = n; }
    size = n;
    return p.get();
  }
};

// ---- compression ----
class Compressor {
 public:
  Compressor(Compression c, int level);
  ~Compressor();
  // Compresses src into out (resized, capacity reused).
  void compress(const uint8_t* src, size_t n, std::vector<uint8_t>& out);

 private:
  Compression c_;
  int level_;
  void* zctx_ = nullptr;
  void* lctx_ = nullptr;
};

class Decompressor {
 public:
  Decompressor();
  ~Decompressor();
  // Decompresses a chunk's records into out (exactly `size` bytes) or throws Error at `offset`.
  const uint8_t* decompress(const std::string& compression, const uint8_t* src, uint64_t n, uint64_t size,
                            Buffer& out, uint64_t offset);

 private:
  void* zctx_ = nullptr;
  void* lctx_ = nullptr;
};

}  // namespace pbd::mcap::detail
