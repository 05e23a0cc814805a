// Record encoding/decoding, CRC-32, errors and the compression codecs.
#include "detail.hpp"

#include <lz4frame.h>
#include <zstd.h>

#include <array>
#include <cstdio>

namespace pbd::mcap {

namespace {
// CRC-32 (reflected polynomial 0xEDB88320), slicing by 8.
struct CrcTables {
  uint32_t t[8][256];
  CrcTables() {
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[0][i] = c;
    }
    for (uint32_t i = 0; i < 256; ++i)
      for (int s = 1; s < 8; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xFF];
  }
};
const CrcTables& tables() {
  static const CrcTables tb;
  return tb;
}
}  // namespace

uint32_t crc32(uint32_t crc, const void* data, size_t size) {
  const auto& t = tables().t;
  const auto* p = static_cast<const uint8_t*>(data);
  uint32_t c = ~crc;
  while (size >= 8) {
    uint32_t lo = c ^ detail::load_u32(p);
    uint32_t hi = detail::load_u32(p + 4);
    c = t[7][lo & 0xFF] ^ t[6][(lo >> 8) & 0xFF] ^ t[5][(lo >> 16) & 0xFF] ^ t[4][lo >> 24] ^
        t[3][hi & 0xFF] ^ t[2][(hi >> 8) & 0xFF] ^ t[1][(hi >> 16) & 0xFF] ^ t[0][hi >> 24];
    p += 8;
    size -= 8;
  }
  while (size--) c = t[0][(c ^ *p++) & 0xFF] ^ (c >> 8);
  return ~c;
}

std::string op_name(uint8_t opcode) {
  static const char* names[] = {nullptr, "Header", "Footer", "Schema", "Channel", "Message", "Chunk",
                                "Message Index", "Chunk Index", "Attachment", "Attachment Index",
                                "Statistics", "Metadata", "Metadata Index", "Summary Offset", "Data End"};
  char hex[8];
  std::snprintf(hex, sizeof hex, "0x%02X", opcode);
  if (opcode >= 1 && opcode <= 0x0F) return std::string(names[opcode]) + " (" + hex + ")";
  return std::string("unknown record (") + hex + ")";
}

namespace {
std::string format_error(const std::string& what, uint64_t offset, int opcode, const std::string& path) {
  std::string s = "mcap: ";
  if (!path.empty()) s += path + ": ";
  s += "at byte " + std::to_string(offset);
  if (opcode >= 0) s += ", " + op_name(uint8_t(opcode)) + " record";
  return s + ": " + what;
}
}  // namespace

Error::Error(std::string what, uint64_t offset, int opcode, std::string path)
    : std::runtime_error(format_error(what, offset, opcode, path)), offset_(offset), opcode_(opcode),
      reason_(std::move(what)) {}

const char* compression_name(Compression c) {
  switch (c) {
    case Compression::Lz4: return "lz4";
    case Compression::Zstd: return "zstd";
    default: return "";
  }
}

namespace detail {

void put_kv(std::vector<uint8_t>& b, const KeyValues& m) {
  size_t at = b.size();
  put_u32(b, 0);
  for (const auto& [k, v] : m) {
    put_str(b, k);
    put_str(b, v);
  }
  uint32_t len = uint32_t(b.size() - at - 4);
  for (int i = 0; i < 4; ++i) b[at + i] = uint8_t(len >> (8 * i));
}
void put_u16_u64_map(std::vector<uint8_t>& b, const std::map<uint16_t, uint64_t>& m) {
  put_u32(b, uint32_t(m.size() * 10));
  for (const auto& [k, v] : m) {
    put_u16(b, k);
    put_u64(b, v);
  }
}

void encode_schema(std::vector<uint8_t>& b, const Schema& s) {
  put_u16(b, s.id);
  put_str(b, s.name);
  put_str(b, s.encoding);
  put_u32(b, uint32_t(s.data.size()));
  put_bytes(b, s.data.data(), s.data.size());
}
void encode_channel(std::vector<uint8_t>& b, const Channel& c) {
  put_u16(b, c.id);
  put_u16(b, c.schema_id);
  put_str(b, c.topic);
  put_str(b, c.message_encoding);
  put_kv(b, c.metadata);
}
void encode_attachment(std::vector<uint8_t>& b, const Attachment& a) {
  size_t at = b.size();
  put_u64(b, a.log_time);
  put_u64(b, a.create_time);
  put_str(b, a.name);
  put_str(b, a.media_type);
  put_u64(b, a.data.size());
  put_bytes(b, a.data.data(), a.data.size());
  put_u32(b, crc32(0, b.data() + at, b.size() - at));
}
void encode_metadata(std::vector<uint8_t>& b, const Metadata& m) {
  put_str(b, m.name);
  put_kv(b, m.metadata);
}
void encode_chunk_index(std::vector<uint8_t>& b, const ChunkIndex& c) {
  put_u64(b, c.message_start_time);
  put_u64(b, c.message_end_time);
  put_u64(b, c.chunk_start_offset);
  put_u64(b, c.chunk_length);
  put_u16_u64_map(b, c.message_index_offsets);
  put_u64(b, c.message_index_length);
  put_str(b, c.compression);
  put_u64(b, c.compressed_size);
  put_u64(b, c.uncompressed_size);
}
void encode_attachment_index(std::vector<uint8_t>& b, const AttachmentIndex& a) {
  put_u64(b, a.offset);
  put_u64(b, a.length);
  put_u64(b, a.log_time);
  put_u64(b, a.create_time);
  put_u64(b, a.data_size);
  put_str(b, a.name);
  put_str(b, a.media_type);
}
void encode_metadata_index(std::vector<uint8_t>& b, const MetadataIndex& m) {
  put_u64(b, m.offset);
  put_u64(b, m.length);
  put_str(b, m.name);
}
void encode_statistics(std::vector<uint8_t>& b, const Statistics& s) {
  put_u64(b, s.message_count);
  put_u16(b, s.schema_count);
  put_u32(b, s.channel_count);
  put_u32(b, s.attachment_count);
  put_u32(b, s.metadata_count);
  put_u32(b, s.chunk_count);
  put_u64(b, s.message_start_time);
  put_u64(b, s.message_end_time);
  put_u16_u64_map(b, s.channel_message_counts);
}

// ---- Cursor ----
void Cursor::fail(const std::string& what) const {
  std::string w = what;
  if (where_) w += std::string(" (") + where_ + ")";
  throw Error(w, base_, op_);
}
void Cursor::fail_short(uint64_t k, const char* field) const {
  fail(std::string("record too short for field '") + field + "': needs " + std::to_string(k) +
       " bytes at content offset " + std::to_string(pos_) + ", " + std::to_string(n_ - pos_) + " left");
}
std::string Cursor::str(const char* field) {
  uint64_t len = u32(field);
  if (len > left()) fail(std::string("string '") + field + "' of " + std::to_string(len) + " bytes exceeds the record (" + std::to_string(left()) + " left)");
  std::string s(reinterpret_cast<const char*>(p_ + pos_), size_t(len));
  pos_ += len;
  return s;
}
const uint8_t* Cursor::bytes32(const char* field, uint64_t& len) {
  len = u32(field);
  if (len > left()) fail(std::string("'") + field + "' of " + std::to_string(len) + " bytes exceeds the record (" + std::to_string(left()) + " left)");
  const uint8_t* r = p_ + pos_;
  pos_ += len;
  return r;
}
const uint8_t* Cursor::bytes64(const char* field, uint64_t& len) {
  len = u64(field);
  if (len > left()) fail(std::string("'") + field + "' of " + std::to_string(len) + " bytes exceeds the record (" + std::to_string(left()) + " left)");
  const uint8_t* r = p_ + pos_;
  pos_ += len;
  return r;
}
KeyValues Cursor::kv(const char* field) {
  uint64_t len = 0;
  const uint8_t* p = bytes32(field, len);
  Cursor c(p, len, base_, op_, where_);
  KeyValues m;
  while (c.left()) {
    std::string k = c.str(field);
    m[k] = c.str(field);
  }
  return m;
}
std::map<uint16_t, uint64_t> Cursor::u16_u64_map(const char* field) {
  uint64_t len = 0;
  const uint8_t* p = bytes32(field, len);
  if (len % 10) fail(std::string("map '") + field + "' of " + std::to_string(len) + " bytes is not a whole number of uint16/uint64 entries");
  std::map<uint16_t, uint64_t> m;
  for (uint64_t i = 0; i < len; i += 10) m[load_u16(p + i)] = load_u64(p + i + 2);
  return m;
}

Schema decode_schema(Cursor& c) {
  Schema s;
  s.id = c.u16("id");
  s.name = c.str("name");
  s.encoding = c.str("encoding");
  uint64_t n = 0;
  const uint8_t* d = c.bytes32("data", n);
  s.data.assign(d, d + n);
  return s;
}
Channel decode_channel(Cursor& c) {
  Channel ch;
  ch.id = c.u16("id");
  ch.schema_id = c.u16("schema_id");
  ch.topic = c.str("topic");
  ch.message_encoding = c.str("message_encoding");
  ch.metadata = c.kv("metadata");
  return ch;
}
Attachment decode_attachment(Cursor& c, bool verify_crc, const uint8_t* content) {
  Attachment a;
  a.log_time = c.u64("log_time");
  a.create_time = c.u64("create_time");
  a.name = c.str("name");
  a.media_type = c.str("media_type");
  uint64_t n = 0;
  const uint8_t* d = c.bytes64("data", n);
  uint64_t covered = c.pos();
  uint32_t crc = c.u32("crc");
  if (verify_crc && crc != 0) {
    uint32_t actual = crc32(0, content, size_t(covered));
    if (actual != crc) c.fail("CRC mismatch: stored " + std::to_string(crc) + ", computed " + std::to_string(actual));
  }
  a.data.assign(d, d + n);
  return a;
}
Metadata decode_metadata(Cursor& c) {
  Metadata m;
  m.name = c.str("name");
  m.metadata = c.kv("metadata");
  return m;
}
ChunkIndex decode_chunk_index(Cursor& c) {
  ChunkIndex x;
  x.message_start_time = c.u64("message_start_time");
  x.message_end_time = c.u64("message_end_time");
  x.chunk_start_offset = c.u64("chunk_start_offset");
  x.chunk_length = c.u64("chunk_length");
  x.message_index_offsets = c.u16_u64_map("message_index_offsets");
  x.message_index_length = c.u64("message_index_length");
  x.compression = c.str("compression");
  x.compressed_size = c.u64("compressed_size");
  x.uncompressed_size = c.u64("uncompressed_size");
  return x;
}
AttachmentIndex decode_attachment_index(Cursor& c) {
  AttachmentIndex a;
  a.offset = c.u64("offset");
  a.length = c.u64("length");
  a.log_time = c.u64("log_time");
  a.create_time = c.u64("create_time");
  a.data_size = c.u64("data_size");
  a.name = c.str("name");
  a.media_type = c.str("media_type");
  return a;
}
MetadataIndex decode_metadata_index(Cursor& c) {
  MetadataIndex m;
  m.offset = c.u64("offset");
  m.length = c.u64("length");
  m.name = c.str("name");
  return m;
}
Statistics decode_statistics(Cursor& c) {
  Statistics s;
  s.message_count = c.u64("message_count");
  s.schema_count = c.u16("schema_count");
  s.channel_count = c.u32("channel_count");
  s.attachment_count = c.u32("attachment_count");
  s.metadata_count = c.u32("metadata_count");
  s.chunk_count = c.u32("chunk_count");
  s.message_start_time = c.u64("message_start_time");
  s.message_end_time = c.u64("message_end_time");
  s.channel_message_counts = c.u16_u64_map("channel_message_counts");
  return s;
}
SummaryOffset decode_summary_offset(Cursor& c) {
  SummaryOffset s;
  s.group_opcode = c.u8("group_opcode");
  s.group_start = c.u64("group_start");
  s.group_length = c.u64("group_length");
  return s;
}
void decode_message(Cursor& c, MessageView& m) {
  m.channel_id = c.u16("channel_id");
  m.sequence = c.u32("sequence");
  m.log_time = c.u64("log_time");
  m.publish_time = c.u64("publish_time");
  uint64_t n = 0;
  m.data = c.rest(n);
  m.size = size_t(n);
}
ChunkHeader decode_chunk(Cursor& c) {
  ChunkHeader h;
  h.start_time = c.u64("message_start_time");
  h.end_time = c.u64("message_end_time");
  h.uncompressed_size = c.u64("uncompressed_size");
  h.uncompressed_crc = c.u32("uncompressed_crc");
  h.compression = c.str("compression");
  h.records = c.bytes64("records", h.records_size);
  return h;
}

// ---- codecs ----
Compressor::Compressor(Compression c, int level) : c_(c), level_(level) {
  if (c_ == Compression::Zstd) {
    zctx_ = ZSTD_createCCtx();
    if (!zctx_) throw Error("cannot create a zstd context", 0);
    ZSTD_CCtx_setParameter(static_cast<ZSTD_CCtx*>(zctx_), ZSTD_c_compressionLevel, level_ ? level_ : 1);
    ZSTD_CCtx_setParameter(static_cast<ZSTD_CCtx*>(zctx_), ZSTD_c_contentSizeFlag, 1);
  } else if (c_ == Compression::Lz4) {
    LZ4F_cctx* cx = nullptr;
    if (LZ4F_isError(LZ4F_createCompressionContext(&cx, LZ4F_VERSION))) throw Error("cannot create an lz4 context", 0);
    lctx_ = cx;
  }
}
Compressor::~Compressor() {
  if (zctx_) ZSTD_freeCCtx(static_cast<ZSTD_CCtx*>(zctx_));
  if (lctx_) LZ4F_freeCompressionContext(static_cast<LZ4F_cctx*>(lctx_));
}
void Compressor::compress(const uint8_t* src, size_t n, std::vector<uint8_t>& out) {
  if (c_ == Compression::Zstd) {
    size_t bound = ZSTD_compressBound(n);
    if (out.capacity() < bound) out.reserve(bound + bound / 8);
    out.resize(bound);
    size_t r = ZSTD_compress2(static_cast<ZSTD_CCtx*>(zctx_), out.data(), bound, src, n);
    if (ZSTD_isError(r)) throw Error(std::string("zstd compression failed: ") + ZSTD_getErrorName(r), 0);
    out.resize(r);
  } else if (c_ == Compression::Lz4) {
    LZ4F_preferences_t prefs;
    std::memset(&prefs, 0, sizeof prefs);
    prefs.frameInfo.blockSizeID = LZ4F_max4MB;
    prefs.frameInfo.contentSize = n;
    prefs.compressionLevel = level_;
    size_t bound = LZ4F_compressBound(n, &prefs) + LZ4F_HEADER_SIZE_MAX + 16;
    if (out.capacity() < bound) out.reserve(bound + bound / 8);
    out.resize(bound);
    auto* cx = static_cast<LZ4F_cctx*>(lctx_);
    size_t pos = LZ4F_compressBegin(cx, out.data(), bound, &prefs);
    if (LZ4F_isError(pos)) throw Error(std::string("lz4 compression failed: ") + LZ4F_getErrorName(pos), 0);
    size_t r = LZ4F_compressUpdate(cx, out.data() + pos, bound - pos, src, n, nullptr);
    if (LZ4F_isError(r)) throw Error(std::string("lz4 compression failed: ") + LZ4F_getErrorName(r), 0);
    pos += r;
    r = LZ4F_compressEnd(cx, out.data() + pos, bound - pos, nullptr);
    if (LZ4F_isError(r)) throw Error(std::string("lz4 compression failed: ") + LZ4F_getErrorName(r), 0);
    out.resize(pos + r);
  } else {
    out.assign(src, src + n);
  }
}

Decompressor::Decompressor() = default;
Decompressor::~Decompressor() {
  if (zctx_) ZSTD_freeDCtx(static_cast<ZSTD_DCtx*>(zctx_));
  if (lctx_) LZ4F_freeDecompressionContext(static_cast<LZ4F_dctx*>(lctx_));
}
const uint8_t* Decompressor::decompress(const std::string& compression, const uint8_t* src, uint64_t n,
                                        uint64_t size, Buffer& out, uint64_t offset) {
  constexpr int op = int(Op::Chunk);
  if (compression.empty()) {
    if (n != size) throw Error("uncompressed chunk holds " + std::to_string(n) + " record bytes but declares uncompressed_size " + std::to_string(size), offset, op);
    return src;
  }
  if (compression == "zstd") {
    unsigned long long declared = ZSTD_getFrameContentSize(src, size_t(n));
    if (declared == ZSTD_CONTENTSIZE_ERROR) throw Error("not a zstd frame", offset, op);
    if (declared != ZSTD_CONTENTSIZE_UNKNOWN && declared > size)
      throw Error("zstd frame declares " + std::to_string(declared) + " bytes, the chunk uncompressed_size " + std::to_string(size), offset, op);
    if (!zctx_) zctx_ = ZSTD_createDCtx();
    if (!zctx_) throw Error("cannot create a zstd context", offset, op);
    uint8_t* dst = out.reserve(size_t(size));
    size_t r = ZSTD_decompressDCtx(static_cast<ZSTD_DCtx*>(zctx_), dst, size_t(size), src, size_t(n));
    if (ZSTD_isError(r)) throw Error(std::string("zstd: ") + ZSTD_getErrorName(r), offset, op);
    if (r != size) throw Error("zstd data decompressed to " + std::to_string(r) + " bytes, uncompressed_size says " + std::to_string(size), offset, op);
    return dst;
  }
  if (compression == "lz4") {
    if (!lctx_) {
      LZ4F_dctx* d = nullptr;
      if (LZ4F_isError(LZ4F_createDecompressionContext(&d, LZ4F_VERSION))) throw Error("cannot create an lz4 context", offset, op);
      lctx_ = d;
    }
    auto* d = static_cast<LZ4F_dctx*>(lctx_);
    LZ4F_resetDecompressionContext(d);
    uint8_t* dst = out.reserve(size_t(size) + 1);  // one spare byte detects data beyond uncompressed_size
    size_t in_pos = 0, out_pos = 0, hint = 1;
    while (in_pos < n) {
      size_t in_len = size_t(n - in_pos), out_len = size_t(size + 1 - out_pos);
      hint = LZ4F_decompress(d, dst + out_pos, &out_len, src + in_pos, &in_len, nullptr);
      if (LZ4F_isError(hint)) throw Error(std::string("lz4: ") + LZ4F_getErrorName(hint), offset, op);
      in_pos += in_len;
      out_pos += out_len;
      if (out_pos > size) throw Error("lz4 data decompresses to more than uncompressed_size " + std::to_string(size), offset, op);
      if (hint == 0 && in_pos < n) {
        // another frame follows (concatenated frames are valid LZ4)
        continue;
      }
      if (in_len == 0 && out_len == 0) throw Error("lz4 decompression made no progress", offset, op);
    }
    if (hint != 0) throw Error("lz4 frame is truncated", offset, op);
    if (out_pos != size) throw Error("lz4 data decompressed to " + std::to_string(out_pos) + " bytes, uncompressed_size says " + std::to_string(size), offset, op);
    return dst;
  }
  throw Error("unsupported compression '" + compression + "' (supported: '', 'lz4', 'zstd')", offset, op);
}

}  // namespace detail
}  // namespace pbd::mcap
