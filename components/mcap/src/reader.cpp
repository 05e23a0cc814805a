// The MCAP reader: summary and index based reads, linear scans (also of files without or with a broken
// summary), and recover(). Every length is checked against the file size and the caps before use.
#include "detail.hpp"

#include <algorithm>
#include <cerrno>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace pbd::mcap {
using namespace detail;

struct Reader::Impl {
  Decompressor decompressor;
  Buffer chunk_buf;                // decompressed chunk records
  std::vector<uint8_t> rec;        // one record's bytes read from the file
  std::vector<uint8_t> idx;        // a message index record
  std::vector<std::pair<uint64_t, uint64_t>> entries;
  // A read window: small records are served from one pread of up to kWindow bytes (syscalls are the cost of
  // scanning files of small records).
  static constexpr uint64_t kWindow = 256 * 1024;
  Buffer win;
  uint64_t win_off = 0, win_len = 0;
};

namespace {
std::string at_inside(uint64_t pos) { return "inside the chunk at uncompressed offset " + std::to_string(pos); }
}  // namespace

Reader::Reader(const std::string& path, ReaderOptions options) : path_(path), opt_(options) {
  impl_ = std::make_unique<Impl>();
  fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) throw Error(std::string("cannot open: ") + std::strerror(errno), 0, -1, path);
  struct stat st {};
  if (::fstat(fd_, &st) != 0) {
    ::close(fd_);
    fd_ = -1;
    throw Error(std::string("cannot stat: ") + std::strerror(errno), 0, -1, path);
  }
  size_ = uint64_t(st.st_size);
  open_checks();
}

Reader::Reader(const void* data, size_t size, ReaderOptions options, std::string name)
    : path_(std::move(name)), opt_(options), size_(size) {
  mem_ = static_cast<const uint8_t*>(data);
  impl_ = std::make_unique<Impl>();
  open_checks();
}

void Reader::open_checks() {
  std::vector<uint8_t> b;
  if (size_ < sizeof kMagic + kRecordHeader) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    throw Error("file of " + std::to_string(size_) + " bytes is too short to be an MCAP file", 0, -1, path_);
  }
  try {
    read_at(0, sizeof kMagic + kRecordHeader, b, -1);
    if (std::memcmp(b.data(), kMagic, 5) != 0) throw Error("not an MCAP file (bad magic)", 0);
    if (b[5] != kMagic[5]) throw Error("unsupported MCAP major version '" + std::string(1, char(b[5])) + "'", 5);
    if (std::memcmp(b.data() + 6, kMagic + 6, 2) != 0) throw Error("not an MCAP file (bad magic)", 0);
    if (b[8] != uint8_t(Op::Header)) throw Error("the first record is not a Header", 8, b[8]);
    uint64_t len = load_u64(b.data() + 9);
    if (len > size_ - 17 || len > opt_.max_record_size)
      throw Error("record length " + std::to_string(len) + " exceeds the file or the cap", 8, b[8]);
    read_at(17, len, b, b[8]);
    Cursor c(b.data(), len, 8, b[8]);
    header_.profile = c.str("profile");
    header_.library = c.str("library");
  } catch (const Error& e) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    throw Error(e.reason(), e.offset(), e.opcode(), path_);
  }
  load_summary();
}

Reader::~Reader() {
  if (fd_ >= 0) ::close(fd_);
}

void Reader::read_at(uint64_t offset, uint64_t n, std::vector<uint8_t>& into, int opcode) {
  if (offset > size_ || n > size_ - offset)
    throw Error("needs " + std::to_string(n) + " bytes at offset " + std::to_string(offset) + " but the file has " + std::to_string(size_), offset, opcode);
  into.resize(size_t(n));
  if (mem_) {
    if (n) std::memcpy(into.data(), mem_ + offset, size_t(n));
    return;
  }
  auto& I = *impl_;
  if (n <= I.kWindow) {
    if (!(offset >= I.win_off && offset + n <= I.win_off + I.win_len)) {
      const uint64_t len = std::min<uint64_t>(I.kWindow, size_ - offset);
      uint8_t* w = I.win.reserve(size_t(I.kWindow));
      I.win_len = 0;
      size_t got = 0;
      while (got < len) {
        ssize_t r = ::pread(fd_, w + got, size_t(len - got), off_t(offset + got));
        if (r < 0 && errno == EINTR) continue;
        if (r < 0) throw Error(std::string("read failed: ") + std::strerror(errno), offset + got, opcode);
        if (r == 0) throw Error("file ended early (truncated while reading?)", offset + got, opcode);
        got += size_t(r);
      }
      I.win_off = offset;
      I.win_len = len;
    }
    if (n) std::memcpy(into.data(), I.win.p.get() + (offset - I.win_off), size_t(n));
    return;
  }
  size_t done = 0;
  while (done < n) {
    ssize_t r = ::pread(fd_, into.data() + done, size_t(n - done), off_t(offset + done));
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) throw Error(std::string("read failed: ") + std::strerror(errno), offset + done, opcode);
    if (r == 0) throw Error("file ended early (truncated while reading?)", offset + done, opcode);
    done += size_t(r);
  }
}

void Reader::load_summary() {
  summary_ok_ = false;
  if (size_ < sizeof kMagic + kRecordHeader + kFooterTail) {
    summary_problem_ = "no Footer (file too short: truncated or still being written)";
    return;
  }
  try {
    std::vector<uint8_t> f;
    const uint64_t footer_pos = size_ - kFooterTail;
    read_at(footer_pos, kFooterTail, f, int(Op::Footer));
    if (std::memcmp(f.data() + kRecordHeader + kFooterContent, kMagic, sizeof kMagic) != 0)
      throw Error("no trailing magic (file truncated or still being written)", size_ - 8);
    if (f[0] != uint8_t(Op::Footer) || load_u64(f.data() + 1) != kFooterContent)
      throw Error("no Footer before the trailing magic", footer_pos, f[0]);
    const uint64_t summary_start = load_u64(f.data() + 9);
    const uint64_t offsets_start = load_u64(f.data() + 17);
    const uint32_t crc = load_u32(f.data() + 25);
    if (summary_start == 0) {
      summary_problem_ = "no summary (the writer wrote none)";
      return;
    }
    if (summary_start < sizeof kMagic + kRecordHeader || summary_start > footer_pos)
      throw Error("summary_start " + std::to_string(summary_start) + " is outside the file", footer_pos, f[0]);
    if (offsets_start != 0 && (offsets_start < summary_start || offsets_start > footer_pos))
      throw Error("summary_offset_start " + std::to_string(offsets_start) + " is outside the summary", footer_pos, f[0]);
    const uint64_t n = footer_pos - summary_start;
    if (n > opt_.max_summary_size)
      throw Error("summary of " + std::to_string(n) + " bytes exceeds the cap max_summary_size", summary_start);
    std::vector<uint8_t> s;
    read_at(summary_start, n + kRecordHeader + 16, s, -1);
    if (opt_.verify_crcs && crc != 0) {
      uint32_t actual = crc32(0, s.data(), s.size());
      if (actual != crc) throw Error("summary CRC mismatch: stored " + std::to_string(crc) + ", computed " + std::to_string(actual), footer_pos, f[0]);
    }
    Summary sum;
    uint64_t pos = 0;
    while (pos < n) {
      const uint64_t at = summary_start + pos;
      if (n - pos < kRecordHeader) throw Error("truncated record header in the summary", at);
      const uint8_t op = s[pos];
      const uint64_t len = load_u64(s.data() + pos + 1);
      if (len > n - pos - kRecordHeader) throw Error("record length " + std::to_string(len) + " exceeds the summary", at, op);
      Cursor c(s.data() + pos + kRecordHeader, len, at, op);
      switch (Op(op)) {
        case Op::Schema: { Schema x = decode_schema(c); if (x.id) sum.schemas[x.id] = std::move(x); break; }
        case Op::Channel: { Channel x = decode_channel(c); sum.channels[x.id] = std::move(x); break; }
        case Op::ChunkIndex: sum.chunk_indexes.push_back(decode_chunk_index(c)); break;
        case Op::AttachmentIndex: sum.attachment_indexes.push_back(decode_attachment_index(c)); break;
        case Op::MetadataIndex: sum.metadata_indexes.push_back(decode_metadata_index(c)); break;
        case Op::Statistics: sum.statistics = decode_statistics(c); break;
        case Op::SummaryOffset: sum.summary_offsets.push_back(decode_summary_offset(c)); break;
        default: break;  // unknown or irrelevant records are skipped, as the specification asks
      }
      pos += kRecordHeader + len;
    }
    // Cross-checks: every index points inside the data section, every channel's schema exists.
    for (const auto& [id, ch] : sum.channels)
      if (ch.schema_id != 0 && !sum.schemas.count(ch.schema_id))
        throw Error("channel " + std::to_string(id) + " names unknown schema " + std::to_string(ch.schema_id), summary_start, int(Op::Channel));
    for (const auto& ci : sum.chunk_indexes) {
      if (ci.chunk_start_offset < 8 || ci.chunk_length < kRecordHeader || ci.chunk_start_offset > summary_start ||
          ci.chunk_length > summary_start - ci.chunk_start_offset)
        throw Error("chunk index points outside the data section (chunk at " + std::to_string(ci.chunk_start_offset) + ", " + std::to_string(ci.chunk_length) + " bytes)", summary_start, int(Op::ChunkIndex));
      for (const auto& [ch, off] : ci.message_index_offsets)
        if (off < ci.chunk_start_offset + ci.chunk_length || off >= summary_start || !sum.channels.count(ch))
          throw Error("chunk index at " + std::to_string(ci.chunk_start_offset) + ": message index of channel " + std::to_string(ch) + " at " + std::to_string(off) + " is out of place", summary_start, int(Op::ChunkIndex));
    }
    for (const auto& ai : sum.attachment_indexes)
      if (ai.offset > summary_start || ai.length > summary_start - ai.offset || ai.length < kRecordHeader)
        throw Error("attachment index points outside the data section", summary_start, int(Op::AttachmentIndex));
    for (const auto& mi : sum.metadata_indexes)
      if (mi.offset > summary_start || mi.length > summary_start - mi.offset || mi.length < kRecordHeader)
        throw Error("metadata index points outside the data section", summary_start, int(Op::MetadataIndex));
    std::stable_sort(sum.chunk_indexes.begin(), sum.chunk_indexes.end(),
                     [](const ChunkIndex& a, const ChunkIndex& b) { return a.chunk_start_offset < b.chunk_start_offset; });
    summary_ = std::move(sum);
    summary_ok_ = true;
    summary_problem_.clear();
  } catch (const Error& e) {
    summary_ = Summary{};
    summary_problem_ = e.what();
  }
}

namespace {
bool in_range(uint64_t t, const ReadOptions& o) {
  return t >= o.start_time && (o.end_time == UINT64_MAX || t < o.end_time);
}
}  // namespace

ScanReport Reader::scan(const RecordVisitor& v, bool tolerate) {
  ScanReport rep;
  std::map<uint16_t, Schema> schemas;
  std::map<uint16_t, Channel> channels;
  uint32_t crc = crc32(0, kMagic, sizeof kMagic);
  uint64_t pos = sizeof kMagic;
  rep.valid_end = pos;
  auto& rec = impl_->rec;
  auto deliver_message = [&](Cursor& c) {
    MessageView m;
    decode_message(c, m);
    auto it = channels.find(m.channel_id);
    if (it == channels.end())
      throw Error("message on channel " + std::to_string(m.channel_id) + " without a Channel record before it", pos, int(Op::Message));
    m.channel = &it->second;
    auto s = schemas.find(it->second.schema_id);
    if (s != schemas.end()) m.schema = &s->second;
    if (v.message) v.message(m);
  };
  try {
    for (;;) {
      if (pos == size_) throw Error("the data section ends without Data End (file truncated)", pos);
      if (size_ - pos < kRecordHeader) throw Error("truncated record header (" + std::to_string(size_ - pos) + " bytes left)", pos);
      read_at(pos, kRecordHeader, rec, -1);
      const uint8_t op = rec[0];
      const uint64_t len = load_u64(rec.data() + 1);
      const uint8_t hdr[kRecordHeader] = {rec[0], rec[1], rec[2], rec[3], rec[4], rec[5], rec[6], rec[7], rec[8]};
      if (len > size_ - pos - kRecordHeader)
        throw Error("record length " + std::to_string(len) + " exceeds the file (" + std::to_string(size_ - pos - kRecordHeader) + " bytes left: truncated?)", pos, op);
      if (len > opt_.max_record_size)
        throw Error("record length " + std::to_string(len) + " exceeds the cap max_record_size " + std::to_string(opt_.max_record_size), pos, op);
      if (op == uint8_t(Op::DataEnd) || op == uint8_t(Op::Footer)) {
        read_at(pos + kRecordHeader, len, rec, op);
        if (op == uint8_t(Op::DataEnd) && opt_.verify_crcs) {
          Cursor c(rec.data(), len, pos, op);
          uint32_t stored = c.u32("data_section_crc");
          if (stored != 0 && stored != crc)
            throw Error("data section CRC mismatch: stored " + std::to_string(stored) + ", computed " + std::to_string(crc), pos, op);
        }
        rep.valid_end = pos + kRecordHeader + len;
        rep.complete = true;
        if (v.record_end) v.record_end(op, pos, rep.valid_end);
        break;
      }
      read_at(pos + kRecordHeader, len, rec, op);
      Cursor c(rec.data(), len, pos, op);
      switch (Op(op)) {
        case Op::Header:
          if (pos != 8) throw Error("a second Header", pos, op);
          {
            Header h;
            h.profile = c.str("profile");
            h.library = c.str("library");
            if (v.header) v.header(h);
          }
          break;
        case Op::Schema: {
          Schema s = decode_schema(c);
          if (s.id == 0) break;  // id 0 is invalid and ignored
          if (v.schema) v.schema(s);
          schemas[s.id] = std::move(s);
          break;
        }
        case Op::Channel: {
          Channel ch = decode_channel(c);
          if (v.channel) v.channel(ch);
          channels[ch.id] = std::move(ch);
          break;
        }
        case Op::Message: deliver_message(c); break;
        case Op::Chunk: {
          ChunkHeader h = decode_chunk(c);
          if (h.uncompressed_size > opt_.max_chunk_uncompressed_size)
            throw Error("uncompressed_size " + std::to_string(h.uncompressed_size) + " exceeds the cap max_chunk_uncompressed_size " + std::to_string(opt_.max_chunk_uncompressed_size), pos, op);
          const uint8_t* r = impl_->decompressor.decompress(h.compression, h.records, h.records_size, h.uncompressed_size, impl_->chunk_buf, pos);
          if (opt_.verify_crcs && h.uncompressed_crc != 0) {
            uint32_t actual = crc32(0, r, size_t(h.uncompressed_size));
            if (actual != h.uncompressed_crc)
              throw Error("chunk CRC mismatch: stored " + std::to_string(h.uncompressed_crc) + ", computed " + std::to_string(actual), pos, op);
          }
          // Pass 1 validates every record of the chunk; pass 2 delivers: a bad chunk delivers nothing.
          for (int pass = 0; pass < 2; ++pass) {
            uint64_t q = 0;
            while (q < h.uncompressed_size) {
              const std::string where = pass == 0 ? at_inside(q) : std::string();
              if (h.uncompressed_size - q < kRecordHeader) throw Error("truncated record header " + at_inside(q), pos, op);
              const uint8_t iop = r[q];
              const uint64_t ilen = load_u64(r + q + 1);
              if (ilen > h.uncompressed_size - q - kRecordHeader)
                throw Error(op_name(iop) + " record length " + std::to_string(ilen) + " exceeds the chunk " + at_inside(q), pos, op);
              Cursor ic(r + q + kRecordHeader, ilen, pos, iop, where.empty() ? nullptr : where.c_str());
              if (iop == uint8_t(Op::Message)) {
                if (pass == 0) {
                  MessageView m;
                  decode_message(ic, m);
                } else {
                  deliver_message(ic);
                }
              } else if (iop == uint8_t(Op::Schema)) {
                Schema s = decode_schema(ic);
                if (pass == 1 && s.id != 0) {
                  if (v.schema) v.schema(s);
                  schemas[s.id] = std::move(s);
                }
              } else if (iop == uint8_t(Op::Channel)) {
                Channel ch = decode_channel(ic);
                if (pass == 1) {
                  if (v.channel) v.channel(ch);
                  channels[ch.id] = std::move(ch);
                }
              }
              q += kRecordHeader + ilen;
            }
          }
          ++rep.chunks;
          break;
        }
        case Op::Attachment: {
          Attachment a = decode_attachment(c, opt_.verify_crcs, rec.data());
          if (v.attachment) v.attachment(a, pos);
          break;
        }
        case Op::Metadata: {
          Metadata m = decode_metadata(c);
          if (v.metadata) v.metadata(m, pos);
          break;
        }
        default: break;  // message indexes and unknown records are skipped
      }
      if (opt_.verify_crcs) {
        crc = crc32(crc, hdr, sizeof hdr);
        crc = crc32(crc, rec.data(), size_t(len));
      }
      const uint64_t end = pos + kRecordHeader + len;
      rep.valid_end = end;
      if (v.record_end) v.record_end(op, pos, end);
      pos = end;
    }
  } catch (const Error& e) {
    Error with_path(e.reason(), e.offset(), e.opcode(), path_);
    if (!tolerate) throw with_path;
    rep.error = with_path;
  }
  return rep;
}

ScanReport Reader::read_messages(const ReadOptions& o, const std::function<void(const MessageView&)>& on_message) {
  const bool all_topics = o.topics.empty();
  auto topic_wanted = [&](const std::string& t) {
    return all_topics || std::find(o.topics.begin(), o.topics.end(), t) != o.topics.end();
  };
  const bool indexed = o.mode == ReadOptions::Mode::Indexed || (o.mode == ReadOptions::Mode::Auto && summary_ok_);
  if (o.mode == ReadOptions::Mode::Indexed && !summary_ok_)
    throw Error("indexed read impossible: " + summary_problem_, size_, -1, path_);
  if (!indexed) {
    // Linear: channels are learnt as they appear; topic decisions cached per channel id.
    std::map<uint16_t, bool> wanted;
    uint64_t delivered = 0;
    RecordVisitor v;
    v.channel = [&](const Channel& ch) { wanted[ch.id] = topic_wanted(ch.topic); };
    v.message = [&](const MessageView& m) {
      auto it = wanted.find(m.channel_id);
      if (it == wanted.end() || !it->second || !in_range(m.log_time, o)) return;
      ++delivered;
      on_message(m);
    };
    ScanReport r = scan(v, o.tolerate_errors);
    r.messages = delivered;
    return r;
  }

  ScanReport rep;
  rep.indexed = true;
  std::vector<bool> want(65536, false);
  for (const auto& [id, ch] : summary_.channels) want[id] = topic_wanted(ch.topic);
  auto& rec = impl_->rec;
  auto& entries = impl_->entries;
  try {
    for (const auto& ci : summary_.chunk_indexes) {
      if (ci.message_end_time < o.start_time) continue;
      if (o.end_time != UINT64_MAX && ci.message_start_time >= o.end_time) continue;
      bool any = ci.message_index_offsets.empty();  // no message indexes: read the whole chunk
      for (const auto& [ch, off] : ci.message_index_offsets) any = any || want[ch];
      if (!any) continue;
      const uint64_t pos = ci.chunk_start_offset;
      if (ci.chunk_length > opt_.max_record_size) throw Error("chunk length exceeds the cap max_record_size", pos, int(Op::Chunk));
      read_at(pos, ci.chunk_length, rec, int(Op::Chunk));
      if (rec[0] != uint8_t(Op::Chunk)) throw Error("the chunk index points at a " + op_name(rec[0]) + " record", pos, rec[0]);
      const uint64_t len = load_u64(rec.data() + 1);
      if (len != ci.chunk_length - kRecordHeader) throw Error("chunk record length " + std::to_string(len) + " disagrees with the chunk index (" + std::to_string(ci.chunk_length - kRecordHeader) + ")", pos, int(Op::Chunk));
      Cursor c(rec.data() + kRecordHeader, len, pos, int(Op::Chunk));
      ChunkHeader h = decode_chunk(c);
      if (h.uncompressed_size > opt_.max_chunk_uncompressed_size)
        throw Error("uncompressed_size " + std::to_string(h.uncompressed_size) + " exceeds the cap max_chunk_uncompressed_size", pos, int(Op::Chunk));
      const uint8_t* r = impl_->decompressor.decompress(h.compression, h.records, h.records_size, h.uncompressed_size, impl_->chunk_buf, pos);
      if (opt_.verify_crcs && h.uncompressed_crc != 0 && crc32(0, r, size_t(h.uncompressed_size)) != h.uncompressed_crc)
        throw Error("chunk CRC mismatch", pos, int(Op::Chunk));
      ++rep.chunks;
      entries.clear();
      if (ci.message_index_offsets.empty()) {
        for (uint64_t q = 0; q < h.uncompressed_size;) {
          if (h.uncompressed_size - q < kRecordHeader) throw Error("truncated record header " + at_inside(q), pos, int(Op::Chunk));
          const uint64_t ilen = load_u64(r + q + 1);
          if (ilen > h.uncompressed_size - q - kRecordHeader) throw Error("record length exceeds the chunk " + at_inside(q), pos, int(Op::Chunk));
          if (r[q] == uint8_t(Op::Message) && ilen >= 14) entries.emplace_back(load_u64(r + q + kRecordHeader + 6), q);
          q += kRecordHeader + ilen;
        }
      }
      for (const auto& [ch, off] : ci.message_index_offsets) {
        if (!want[ch]) continue;
        auto& ib = impl_->idx;
        read_at(off, kRecordHeader, ib, int(Op::MessageIndex));
        if (ib[0] != uint8_t(Op::MessageIndex)) throw Error("the chunk index points at a " + op_name(ib[0]) + " record, not a Message Index", off, ib[0]);
        const uint64_t ilen = load_u64(ib.data() + 1);
        if (ilen > size_ - off - kRecordHeader || ilen > ci.message_index_length || ilen > opt_.max_record_size)
          throw Error("record length " + std::to_string(ilen) + " exceeds the message index section", off, int(Op::MessageIndex));
        read_at(off + kRecordHeader, ilen, ib, int(Op::MessageIndex));
        Cursor mc(ib.data(), ilen, off, int(Op::MessageIndex));
        if (mc.u16("channel_id") != ch) mc.fail("channel id disagrees with the chunk index");
        uint64_t n = 0;
        const uint8_t* e = mc.bytes32("records", n);
        if (n % 16) mc.fail("records array of " + std::to_string(n) + " bytes is not a whole number of entries");
        for (uint64_t i = 0; i < n; i += 16) {
          const uint64_t t = load_u64(e + i), q = load_u64(e + i + 8);
          if (!in_range(t, o)) continue;
          if (q >= h.uncompressed_size) mc.fail("entry offset " + std::to_string(q) + " is outside the chunk");
          entries.emplace_back(t, q);
        }
      }
      std::sort(entries.begin(), entries.end());
      for (const auto& [t, q] : entries) {
        if (h.uncompressed_size - q < kRecordHeader || r[q] != uint8_t(Op::Message))
          throw Error("message index entry does not point at a Message record " + at_inside(q), pos, int(Op::Chunk));
        const uint64_t mlen = load_u64(r + q + 1);
        if (mlen > h.uncompressed_size - q - kRecordHeader) throw Error("Message record length exceeds the chunk " + at_inside(q), pos, int(Op::Chunk));
        const std::string where = at_inside(q);
        Cursor m(r + q + kRecordHeader, mlen, pos, int(Op::Message), where.c_str());
        MessageView mv;
        decode_message(m, mv);
        auto chit = summary_.channels.find(mv.channel_id);
        if (chit == summary_.channels.end()) throw Error("message on unknown channel " + std::to_string(mv.channel_id) + " " + where, pos, int(Op::Message));
        if (mv.log_time != t) throw Error("message log_time disagrees with its index entry " + where, pos, int(Op::Message));
        if (!want[mv.channel_id]) continue;
        mv.channel = &chit->second;
        auto s = summary_.schemas.find(chit->second.schema_id);
        mv.schema = s == summary_.schemas.end() ? nullptr : &s->second;
        ++rep.messages;
        on_message(mv);
      }
    }
  } catch (const Error& e) {
    throw Error(e.reason(), e.offset(), e.opcode(), path_);
  }
  return rep;
}

std::vector<Attachment> Reader::read_attachments() {
  std::vector<Attachment> out;
  if (summary_ok_) {
    for (const auto& ai : summary_.attachment_indexes) {
      read_at(ai.offset, ai.length, impl_->rec, int(Op::Attachment));
      if (impl_->rec[0] != uint8_t(Op::Attachment) || load_u64(impl_->rec.data() + 1) != ai.length - kRecordHeader)
        throw Error("the attachment index does not point at an Attachment record", ai.offset, impl_->rec[0], path_);
      Cursor c(impl_->rec.data() + kRecordHeader, ai.length - kRecordHeader, ai.offset, int(Op::Attachment));
      out.push_back(decode_attachment(c, opt_.verify_crcs, impl_->rec.data() + kRecordHeader));
    }
    return out;
  }
  RecordVisitor v;
  v.attachment = [&](const Attachment& a, uint64_t) { out.push_back(a); };
  scan(v, false);
  return out;
}

std::vector<Metadata> Reader::read_metadata() {
  std::vector<Metadata> out;
  if (summary_ok_) {
    for (const auto& mi : summary_.metadata_indexes) {
      read_at(mi.offset, mi.length, impl_->rec, int(Op::Metadata));
      if (impl_->rec[0] != uint8_t(Op::Metadata) || load_u64(impl_->rec.data() + 1) != mi.length - kRecordHeader)
        throw Error("the metadata index does not point at a Metadata record", mi.offset, impl_->rec[0], path_);
      Cursor c(impl_->rec.data() + kRecordHeader, mi.length - kRecordHeader, mi.offset, int(Op::Metadata));
      out.push_back(decode_metadata(c));
    }
    return out;
  }
  RecordVisitor v;
  v.metadata = [&](const Metadata& m, uint64_t) { out.push_back(m); };
  scan(v, false);
  return out;
}

RecoverReport recover(const std::string& input, const std::string& output, WriterOptions options) {
  Reader r(input);
  return recover(r, output, std::move(options));
}

RecoverReport recover(Reader& r, const std::string& output, WriterOptions options) {
  RecoverReport rep;
  rep.input_size = r.file_size();
  options.profile = r.header().profile;
  Writer w(output, options);
  std::map<uint16_t, uint16_t> schema_map, channel_map;
  std::map<uint16_t, Schema> pending_schemas;
  RecordVisitor v;
  v.schema = [&](const Schema& s) {
    if (schema_map.count(s.id)) return;
    schema_map[s.id] = w.add_schema(s.name, s.encoding, s.data.data(), s.data.size());
    ++rep.schemas;
  };
  v.channel = [&](const Channel& c) {
    if (channel_map.count(c.id)) return;
    auto s = schema_map.find(c.schema_id);
    channel_map[c.id] = w.add_channel(s == schema_map.end() ? 0 : s->second, c.topic, c.message_encoding, c.metadata);
    ++rep.channels;
  };
  v.message = [&](const MessageView& m) {
    auto c = channel_map.find(m.channel_id);
    if (c == channel_map.end()) return;  // a message without its channel cannot be kept
    w.add_message(c->second, m.sequence, m.log_time, m.publish_time, m.data, m.size);
    ++rep.messages;
  };
  v.attachment = [&](const Attachment& a, uint64_t) { w.add_attachment(a); ++rep.attachments; };
  v.metadata = [&](const Metadata& m, uint64_t) { w.add_metadata(m); ++rep.metadata; };
  ScanReport s = r.scan(v, true);
  rep.chunks = s.chunks;
  rep.valid_end = s.valid_end;
  rep.input_complete = s.complete;
  if (s.error) rep.stopped_because = s.error->what();
  w.close();
  return rep;
}

}  // namespace pbd::mcap
