// The MCAP writer: chunked messages with message indexes, a summary with every index, summary offsets.
#include "detail.hpp"

#include <algorithm>
#include <cerrno>
#include <fcntl.h>
#include <unistd.h>

namespace pbd::mcap {
using namespace detail;

struct Writer::Impl {
  explicit Impl(Compression c, int level) : compressor(c, level) {}
  Compressor compressor;
};

namespace {
[[noreturn]] void io_error(const std::string& what, const std::string& path, uint64_t offset) {
  throw Error(what + ": " + std::strerror(errno), offset, -1, path);
}
}  // namespace

Writer::Writer(const std::string& path, WriterOptions options) : path_(path), opt_(std::move(options)) {
  if (opt_.chunk_size == 0) opt_.chunk_size = 1;
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) io_error("cannot create the file", path, 0);
  impl_ = std::make_unique<Impl>(opt_.compression, opt_.compression_level);
  out_.reserve(std::max<size_t>(opt_.write_buffer, 1 << 16) + (1 << 16));
  chunk_.reserve(size_t(std::min<uint64_t>(opt_.chunk_size, uint64_t(64) << 20)) + (1 << 16));  // grows once beyond
  scratch_.reserve(1 << 16);
  write_raw(kMagic, sizeof kMagic);
  std::vector<uint8_t> h;
  put_str(h, opt_.profile);
  put_str(h, "pbdds-mcap");
  write_record_direct(uint8_t(Op::Header), h);
  apply_durability();
}

Writer::~Writer() {
  try {
    close();
  } catch (...) {
  }
  if (fd_ >= 0) ::close(fd_);
}

uint64_t Writer::bytes_written() const { return offset_ + out_.size(); }

void Writer::write_raw(const void* p, size_t n) {
  if (!closed_ && opt_.data_section_crc) data_crc_ = crc32(data_crc_, p, n);
  if (n >= (1u << 16)) {
    flush_buffer();
    const auto* b = static_cast<const uint8_t*>(p);
    size_t done = 0;
    while (done < n) {
      ssize_t w = ::write(fd_, b + done, n - done);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) io_error("write failed", path_, offset_);
      done += size_t(w);
      offset_ += uint64_t(w);
    }
    return;
  }
  const auto* b = static_cast<const uint8_t*>(p);
  out_.insert(out_.end(), b, b + n);
  if (opt_.durability == Durability::None && out_.size() >= opt_.write_buffer) flush_buffer();
}

void Writer::flush_buffer() {
  size_t done = 0;
  while (done < out_.size()) {
    ssize_t w = ::write(fd_, out_.data() + done, out_.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) io_error("write failed", path_, offset_);
    done += size_t(w);
    offset_ += uint64_t(w);
  }
  out_.clear();
}

void Writer::apply_durability() {
  if (opt_.durability == Durability::None) return;
  flush_buffer();
  if (opt_.durability == Durability::FlushAndSync && ::fdatasync(fd_) != 0) io_error("fdatasync failed", path_, offset_);
}

void Writer::write_record_direct(uint8_t op, const std::vector<uint8_t>& body) {
  uint8_t h[kRecordHeader];
  h[0] = op;
  store_u64(h + 1, body.size());
  write_raw(h, sizeof h);
  write_raw(body.data(), body.size());
}

uint16_t Writer::add_schema(const std::string& name, const std::string& encoding, const void* data, size_t size) {
  if (closed_) throw Error("add_schema after close", bytes_written(), -1, path_);
  if (schemas_.size() >= 65535) throw Error("too many schemas (65535)", bytes_written(), -1, path_);
  Schema s;
  s.id = uint16_t(schemas_.size() + 1);
  s.name = name;
  s.encoding = encoding;
  s.data.assign(static_cast<const uint8_t*>(data), static_cast<const uint8_t*>(data) + size);
  std::vector<uint8_t> b;
  encode_schema(b, s);
  write_record_direct(uint8_t(Op::Schema), b);
  schemas_.push_back(std::move(s));
  ++stats_.schema_count;
  return schemas_.back().id;
}

uint16_t Writer::add_channel(uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                             const KeyValues& metadata) {
  if (closed_) throw Error("add_channel after close", bytes_written(), -1, path_);
  if (schema_id > schemas_.size()) throw Error("add_channel: unknown schema id " + std::to_string(schema_id), bytes_written(), -1, path_);
  if (channels_.size() >= 65535) throw Error("too many channels (65535)", bytes_written(), -1, path_);
  Channel c;
  c.id = uint16_t(channels_.size() + 1);
  c.schema_id = schema_id;
  c.topic = topic;
  c.message_encoding = message_encoding;
  c.metadata = metadata;
  std::vector<uint8_t> b;
  encode_channel(b, c);
  write_record_direct(uint8_t(Op::Channel), b);
  channels_.push_back(std::move(c));
  channel_counts_.push_back(0);
  msg_index_.emplace_back();
  msg_index_.back().reserve(opt_.expected_messages_per_chunk_per_channel);
  chunk_channels_.reserve(channels_.size());
  ++stats_.channel_count;
  return channels_.back().id;
}

void Writer::add_message(uint16_t channel_id, uint32_t sequence, uint64_t log_time, uint64_t publish_time,
                         const void* data, size_t size) {
  if (closed_) throw Error("add_message after close", bytes_written(), -1, path_);
  if (channel_id == 0 || channel_id > channels_.size())
    throw Error("add_message: unknown channel id " + std::to_string(channel_id), bytes_written(), -1, path_);
  if (chunk_messages_ == 0) {
    chunk_start_time_ = chunk_end_time_ = log_time;
  } else {
    chunk_start_time_ = std::min(chunk_start_time_, log_time);
    chunk_end_time_ = std::max(chunk_end_time_, log_time);
  }
  const uint64_t at = chunk_.size();
  uint8_t h[kRecordHeader + 22];
  h[0] = uint8_t(Op::Message);
  store_u64(h + 1, 22 + uint64_t(size));
  h[9] = uint8_t(channel_id);
  h[10] = uint8_t(channel_id >> 8);
  for (int i = 0; i < 4; ++i) h[11 + i] = uint8_t(sequence >> (8 * i));
  store_u64(h + 15, log_time);
  store_u64(h + 23, publish_time);
  chunk_.insert(chunk_.end(), h, h + sizeof h);
  chunk_.insert(chunk_.end(), static_cast<const uint8_t*>(data), static_cast<const uint8_t*>(data) + size);
  auto& idx = msg_index_[channel_id - 1];
  if (idx.empty()) chunk_channels_.push_back(channel_id);
  idx.emplace_back(log_time, at);
  ++chunk_messages_;
  ++channel_counts_[channel_id - 1];
  if (stats_.message_count == 0) {
    stats_.message_start_time = stats_.message_end_time = log_time;
  } else {
    stats_.message_start_time = std::min(stats_.message_start_time, log_time);
    stats_.message_end_time = std::max(stats_.message_end_time, log_time);
  }
  ++stats_.message_count;
  if (chunk_.size() >= opt_.chunk_size ||
      (opt_.chunk_duration_ns && chunk_end_time_ - chunk_start_time_ >= opt_.chunk_duration_ns))
    close_chunk();
}

void Writer::close_chunk() {
  if (chunk_messages_ == 0 && chunk_.empty()) return;
  const uint32_t ucrc = opt_.chunk_crc ? crc32(0, chunk_.data(), chunk_.size()) : 0;
  const uint8_t* records = chunk_.data();
  size_t records_size = chunk_.size();
  if (opt_.compression != Compression::None) {
    impl_->compressor.compress(chunk_.data(), chunk_.size(), packed_);
    records = packed_.data();
    records_size = packed_.size();
  }
  const std::string comp = compression_name(opt_.compression);
  ChunkIndex ci;
  ci.message_start_time = chunk_start_time_;
  ci.message_end_time = chunk_end_time_;
  ci.chunk_start_offset = bytes_written();
  ci.compression = comp;
  ci.compressed_size = records_size;
  ci.uncompressed_size = chunk_.size();
  scratch_.clear();
  put_u8(scratch_, uint8_t(Op::Chunk));
  put_u64(scratch_, 8 + 8 + 8 + 4 + 4 + comp.size() + 8 + records_size);
  put_u64(scratch_, chunk_start_time_);
  put_u64(scratch_, chunk_end_time_);
  put_u64(scratch_, chunk_.size());
  put_u32(scratch_, ucrc);
  put_str(scratch_, comp);
  put_u64(scratch_, records_size);
  write_raw(scratch_.data(), scratch_.size());
  write_raw(records, records_size);
  ci.chunk_length = bytes_written() - ci.chunk_start_offset;

  const uint64_t index_start = bytes_written();
  if (opt_.message_indexes) {
    std::sort(chunk_channels_.begin(), chunk_channels_.end());
    for (uint16_t ch : chunk_channels_) {
      auto& idx = msg_index_[ch - 1];
      if (!std::is_sorted(idx.begin(), idx.end())) std::sort(idx.begin(), idx.end());
      ci.message_index_offsets[ch] = bytes_written();
      scratch_.clear();
      put_u8(scratch_, uint8_t(Op::MessageIndex));
      put_u64(scratch_, 2 + 4 + 16 * uint64_t(idx.size()));
      put_u16(scratch_, ch);
      put_u32(scratch_, uint32_t(16 * idx.size()));
      write_raw(scratch_.data(), scratch_.size());
      for (const auto& [t, off] : idx) {
        uint8_t e[16];
        store_u64(e, t);
        store_u64(e + 8, off);
        write_raw(e, sizeof e);
      }
    }
  }
  ci.message_index_length = bytes_written() - index_start;
  for (uint16_t ch : chunk_channels_) msg_index_[ch - 1].clear();
  chunk_channels_.clear();
  chunk_.clear();
  chunk_messages_ = 0;
  ++stats_.chunk_count;
  summary_.chunk_indexes.push_back(std::move(ci));
  apply_durability();
  if (opt_.on_chunk_durable) opt_.on_chunk_durable(offset_);
}

void Writer::add_attachment(const Attachment& a) {
  if (closed_) throw Error("add_attachment after close", bytes_written(), -1, path_);
  std::vector<uint8_t> b;
  encode_attachment(b, a);
  AttachmentIndex ai;
  ai.offset = bytes_written();
  write_record_direct(uint8_t(Op::Attachment), b);
  ai.length = bytes_written() - ai.offset;
  ai.log_time = a.log_time;
  ai.create_time = a.create_time;
  ai.data_size = a.data.size();
  ai.name = a.name;
  ai.media_type = a.media_type;
  summary_.attachment_indexes.push_back(std::move(ai));
  ++stats_.attachment_count;
  apply_durability();
}

void Writer::add_metadata(const Metadata& m) {
  if (closed_) throw Error("add_metadata after close", bytes_written(), -1, path_);
  std::vector<uint8_t> b;
  encode_metadata(b, m);
  MetadataIndex mi;
  mi.offset = bytes_written();
  write_record_direct(uint8_t(Op::Metadata), b);
  mi.length = bytes_written() - mi.offset;
  mi.name = m.name;
  summary_.metadata_indexes.push_back(std::move(mi));
  ++stats_.metadata_count;
  apply_durability();
}

void Writer::close() {
  if (closed_ || fd_ < 0) return;
  close_chunk();
  // Data End carries the CRC of every byte before it (leading magic included).
  std::vector<uint8_t> de;
  put_u32(de, opt_.data_section_crc ? data_crc_ : 0);
  write_record_direct(uint8_t(Op::DataEnd), de);
  closed_ = true;

  const uint64_t summary_start = bytes_written();
  std::vector<uint8_t> s;  // summary + summary offsets + footer up to its crc
  std::vector<SummaryOffset> groups;
  std::vector<uint8_t> body;
  auto record = [&](Op op, const std::vector<uint8_t>& content) {
    put_u8(s, uint8_t(op));
    put_u64(s, content.size());
    put_bytes(s, content.data(), content.size());
  };
  auto group = [&](Op op, auto&& emit) {
    size_t at = s.size();
    emit();
    if (s.size() > at) groups.push_back({uint8_t(op), summary_start + at, uint64_t(s.size() - at)});
  };
  if (opt_.summary) {
    group(Op::Schema, [&] { for (const auto& x : schemas_) { body.clear(); encode_schema(body, x); record(Op::Schema, body); } });
    group(Op::Channel, [&] { for (const auto& x : channels_) { body.clear(); encode_channel(body, x); record(Op::Channel, body); } });
    stats_.channel_message_counts.clear();
    for (size_t i = 0; i < channel_counts_.size(); ++i)
      if (channel_counts_[i]) stats_.channel_message_counts[uint16_t(i + 1)] = channel_counts_[i];
    group(Op::Statistics, [&] { body.clear(); encode_statistics(body, stats_); record(Op::Statistics, body); });
    group(Op::ChunkIndex, [&] { for (const auto& x : summary_.chunk_indexes) { body.clear(); encode_chunk_index(body, x); record(Op::ChunkIndex, body); } });
    group(Op::AttachmentIndex, [&] { for (const auto& x : summary_.attachment_indexes) { body.clear(); encode_attachment_index(body, x); record(Op::AttachmentIndex, body); } });
    group(Op::MetadataIndex, [&] { for (const auto& x : summary_.metadata_indexes) { body.clear(); encode_metadata_index(body, x); record(Op::MetadataIndex, body); } });
  }
  uint64_t summary_offset_start = 0;
  if (opt_.summary && opt_.summary_offsets && !groups.empty()) {
    summary_offset_start = summary_start + s.size();
    for (const auto& g : groups) {
      body.clear();
      put_u8(body, g.group_opcode);
      put_u64(body, g.group_start);
      put_u64(body, g.group_length);
      record(Op::SummaryOffset, body);
    }
  }
  put_u8(s, uint8_t(Op::Footer));
  put_u64(s, kFooterContent);
  put_u64(s, opt_.summary ? summary_start : 0);
  put_u64(s, summary_offset_start);
  put_u32(s, opt_.summary && opt_.summary_crc ? crc32(0, s.data(), s.size()) : 0);
  put_bytes(s, kMagic, sizeof kMagic);
  write_raw(s.data(), s.size());
  flush_buffer();
  if (opt_.durability == Durability::FlushAndSync && ::fdatasync(fd_) != 0) io_error("fdatasync failed", path_, offset_);
  int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) io_error("close failed", path_, offset_);
}

}  // namespace pbd::mcap
