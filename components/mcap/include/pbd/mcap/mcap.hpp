// pbd::mcap — an MCAP (https://mcap.dev/spec, major version 0) writer and reader written from the public
// specification, free of DDS. See components/mcap/README.md for the durability policy and the limits.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace pbd::mcap {

// Record opcodes of the specification.
enum class Op : uint8_t {
  Header = 0x01, Footer = 0x02, Schema = 0x03, Channel = 0x04, Message = 0x05, Chunk = 0x06,
  MessageIndex = 0x07, ChunkIndex = 0x08, Attachment = 0x09, AttachmentIndex = 0x0A, Statistics = 0x0B,
  Metadata = 0x0C, MetadataIndex = 0x0D, SummaryOffset = 0x0E, DataEnd = 0x0F,
};
// "Message (0x05)", "unknown (0x42)", ...
std::string op_name(uint8_t opcode);

// Every problem with a file: what, where (absolute byte offset in the file; for records inside a chunk the
// offset of the chunk plus " +N" inside its uncompressed records) and in which record.
class Error : public std::runtime_error {
 public:
  Error(std::string what, uint64_t offset, int opcode = -1, std::string path = {});
  uint64_t offset() const { return offset_; }
  int opcode() const { return opcode_; }  // -1: not inside a record (magic, file size, ...)
  const std::string& reason() const { return reason_; }

 private:
  uint64_t offset_;
  int opcode_;
  std::string reason_;
};

enum class Compression { None, Lz4, Zstd };
const char* compression_name(Compression c);  // "", "lz4", "zstd" (the record's compression string)

using KeyValues = std::map<std::string, std::string>;

struct Header { std::string profile, library; };
struct Schema { uint16_t id = 0; std::string name, encoding; std::vector<uint8_t> data; };
struct Channel {
  uint16_t id = 0;
  uint16_t schema_id = 0;  // 0: no schema
  std::string topic, message_encoding;
  KeyValues metadata;
};
// A message as read: data points into the reader's buffer and is valid only during the callback.
struct MessageView {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time = 0, publish_time = 0;
  const uint8_t* data = nullptr;
  size_t size = 0;
  const Channel* channel = nullptr;  // never null when delivered by Reader::read_messages
  const Schema* schema = nullptr;    // null when the channel has no schema
};
struct Attachment {
  uint64_t log_time = 0, create_time = 0;
  std::string name, media_type;
  std::vector<uint8_t> data;
};
struct Metadata { std::string name; KeyValues metadata; };
struct ChunkIndex {
  uint64_t message_start_time = 0, message_end_time = 0, chunk_start_offset = 0, chunk_length = 0;
  std::map<uint16_t, uint64_t> message_index_offsets;
  uint64_t message_index_length = 0;
  std::string compression;
  uint64_t compressed_size = 0, uncompressed_size = 0;
};
struct AttachmentIndex {
  uint64_t offset = 0, length = 0, log_time = 0, create_time = 0, data_size = 0;
  std::string name, media_type;
};
struct MetadataIndex { uint64_t offset = 0, length = 0; std::string name; };
struct Statistics {
  uint64_t message_count = 0;
  uint16_t schema_count = 0;
  uint32_t channel_count = 0, attachment_count = 0, metadata_count = 0, chunk_count = 0;
  uint64_t message_start_time = 0, message_end_time = 0;
  std::map<uint16_t, uint64_t> channel_message_counts;
};
struct SummaryOffset { uint8_t group_opcode = 0; uint64_t group_start = 0, group_length = 0; };

// What a file's summary section holds (or what a linear scan rebuilt).
struct Summary {
  std::map<uint16_t, Schema> schemas;
  std::map<uint16_t, Channel> channels;
  std::vector<ChunkIndex> chunk_indexes;  // in file order
  std::vector<AttachmentIndex> attachment_indexes;
  std::vector<MetadataIndex> metadata_indexes;
  std::optional<Statistics> statistics;
  std::vector<SummaryOffset> summary_offsets;
};

// ---------------------------------------------------------------------------------------------------------
// Writer

// When written bytes reach the disk. Each closed chunk (with its message indexes) is one write; the policy is
// applied right after it, and after every schema/channel/attachment/metadata record and the summary.
enum class Durability {
  None,           // bytes stay in the writer's buffer until it holds write_buffer bytes (or close)
  Flush,          // write(2) after each chunk: survives the process being killed (SIGKILL), not a power cut
  FlushAndSync,   // write(2) + fdatasync(2) after each chunk: also survives a power cut or kernel crash
};

struct WriterOptions {
  Compression compression = Compression::Zstd;
  int compression_level = 0;         // 0: the library's default (zstd 1 — fast; lz4 0)
  uint64_t chunk_size = 1 << 20;     // a chunk is closed once its uncompressed records reach this many bytes
  uint64_t chunk_duration_ns = 0;    // ... or once it spans this much log time (0: no limit)
  Durability durability = Durability::Flush;
  // Called after each chunk was made durable under the policy, with the file size at that point: a file cut
  // there is readable (and recoverable) with every message of every chunk so far.
  std::function<void(uint64_t durable_size)> on_chunk_durable;
  std::string profile;               // the Header's profile ("" or e.g. "ros2"); library is "pbdds-mcap"
  bool chunk_crc = true;             // CRC32 of each chunk's uncompressed records
  bool data_section_crc = true;      // CRC32 in Data End
  bool summary_crc = true;           // CRC32 in the Footer
  bool message_indexes = true;
  bool summary = true;               // schemas, channels, chunk/attachment/metadata indexes, statistics
  bool summary_offsets = true;
  size_t write_buffer = 1 << 20;     // bytes buffered before write(2) under Durability::None
  size_t expected_messages_per_chunk_per_channel = 1024;  // initial reservation of the message indexes
};

// Writes one file. Not thread-safe (one writer per thread or an external lock). Errors throw pbd::mcap::Error
// (I/O errors carry errno text). add_message() neither allocates nor throws once warm (after the first few
// chunks with the same channels and message sizes), except when a chunk is closed and written.
class Writer {
 public:
  Writer(const std::string& path, WriterOptions options = {});
  ~Writer();  // closes (writes the summary) if close() was not called; errors are swallowed there
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  uint16_t add_schema(const std::string& name, const std::string& encoding, const void* data, size_t size);
  uint16_t add_schema(const std::string& name, const std::string& encoding, const std::string& data) {
    return add_schema(name, encoding, data.data(), data.size());
  }
  // schema_id 0 = no schema. Returns the channel id (1, 2, ...).
  uint16_t add_channel(uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                       const KeyValues& metadata = {});
  void add_message(uint16_t channel_id, uint32_t sequence, uint64_t log_time, uint64_t publish_time,
                   const void* data, size_t size);
  void add_attachment(const Attachment& attachment);
  void add_metadata(const Metadata& metadata);
  void close_chunk();  // closes the open chunk now (no-op when empty)
  void close();        // writes Data End, the summary, summary offsets, Footer and magic; idempotent

  uint64_t bytes_written() const;  // file offset of the next byte (including buffered bytes)
  const Statistics& statistics() const { return stats_; }
  const std::string& path() const { return path_; }

 private:
  void write_raw(const void* p, size_t n);
  void flush_buffer();
  void apply_durability();
  void write_record_direct(uint8_t op, const std::vector<uint8_t>& body);
  struct Impl;
  std::string path_;
  WriterOptions opt_;
  int fd_ = -1;
  bool closed_ = false;
  uint64_t offset_ = 0;  // bytes handed to the kernel
  uint32_t data_crc_ = 0;
  std::vector<uint8_t> out_;     // write buffer
  std::vector<uint8_t> chunk_;   // uncompressed records of the open chunk
  std::vector<uint8_t> packed_;  // compressed chunk
  std::vector<uint8_t> scratch_;
  uint64_t chunk_start_time_ = 0, chunk_end_time_ = 0;
  size_t chunk_messages_ = 0;
  std::vector<std::vector<std::pair<uint64_t, uint64_t>>> msg_index_;  // per channel id: (log_time, offset)
  std::vector<uint16_t> chunk_channels_;  // channels with entries in the open chunk
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::vector<uint64_t> channel_counts_;
  Summary summary_;
  Statistics stats_;
  std::unique_ptr<Impl> impl_;  // compression contexts
};

// ---------------------------------------------------------------------------------------------------------
// Reader

struct ReaderOptions {
  // Caps against hostile files, checked before anything is allocated (every length is also checked against
  // the file size). A record larger than a cap is an error naming the cap.
  uint64_t max_record_size = uint64_t(4) << 30;            // any single record, compressed chunks included
  uint64_t max_chunk_uncompressed_size = uint64_t(1) << 30;
  uint64_t max_summary_size = uint64_t(1) << 30;
  bool verify_crcs = true;  // chunk, attachment, summary (and data section in a linear scan) CRCs
};

struct ReadOptions {
  uint64_t start_time = 0;                    // log_time >= start_time
  uint64_t end_time = UINT64_MAX;             // log_time < end_time (UINT64_MAX: no end; then inclusive)
  std::vector<std::string> topics;            // empty: all topics
  enum class Mode { Auto, Indexed, Linear } mode = Mode::Auto;  // Auto: indexed when the summary is usable
  // Linear only: a truncated or corrupt record ends the scan (report in ScanReport) instead of throwing.
  bool tolerate_errors = false;
};

struct ScanReport {
  bool indexed = false;          // the summary/index was used
  uint64_t messages = 0;         // messages delivered
  uint64_t chunks = 0;           // chunks read
  uint64_t valid_end = 0;        // linear: offset just past the last complete, valid record (chunk) read
  bool complete = false;         // linear: reached Data End / the end of the data section cleanly
  std::optional<Error> error;    // linear with tolerate_errors: what ended the scan
};

// Everything a linear scan can see, in file order (for tools and recover()).
struct RecordVisitor {
  std::function<void(const Header&)> header;
  std::function<void(const Schema&)> schema;
  std::function<void(const Channel&)> channel;
  std::function<void(const MessageView&)> message;  // channel/schema pointers set when known, else null
  std::function<void(const Attachment&, uint64_t offset)> attachment;
  std::function<void(const Metadata&, uint64_t offset)> metadata;
  // After each complete top-level record; for a chunk after all of its messages were delivered.
  std::function<void(uint8_t opcode, uint64_t offset, uint64_t end)> record_end;
};

class Reader {
 public:
  explicit Reader(const std::string& path, ReaderOptions options = {});  // throws Error (not MCAP, I/O)
  // A file held in memory (not copied: `data` must outlive the reader); `name` appears in error messages.
  Reader(const void* data, size_t size, ReaderOptions options = {}, std::string name = "<memory>");
  ~Reader();
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  uint64_t file_size() const { return size_; }
  const Header& header() const { return header_; }
  // The summary section is present and passed every check (then reads use it).
  bool has_summary() const { return summary_ok_; }
  // Why the summary cannot be used ("" when it can; "no summary" when the writer wrote none).
  const std::string& summary_problem() const { return summary_problem_; }
  const Summary& summary() const { return summary_; }  // empty unless has_summary()

  // Messages with log_time in [start, end) on the topics, via the chunk index and message indexes when the
  // summary is usable (in log-time order within each chunk, chunks in file order), else by a linear scan (in
  // file order). Throws Error on a bad file unless tolerate_errors (linear) is set.
  ScanReport read_messages(const ReadOptions& options, const std::function<void(const MessageView&)>& on_message);
  // Linear scan of the data section from the start, records inside chunks included. Stops at Data End, at
  // the summary, or at the first bad record (thrown, or reported with tolerate_errors).
  ScanReport scan(const RecordVisitor& visitor, bool tolerate_errors = false);

  std::vector<Attachment> read_attachments();  // via the attachment index (or a linear scan)
  std::vector<Metadata> read_metadata();

 private:
  struct Impl;
  void read_at(uint64_t offset, uint64_t n, std::vector<uint8_t>& into, int opcode);
  void open_checks();
  void load_summary();
  const uint8_t* mem_ = nullptr;
  std::string path_;
  ReaderOptions opt_;
  int fd_ = -1;
  uint64_t size_ = 0;
  Header header_;
  bool summary_ok_ = false;
  std::string summary_problem_;
  Summary summary_;
  std::unique_ptr<Impl> impl_;
};

// ---------------------------------------------------------------------------------------------------------
// Recovery

struct RecoverReport {
  uint64_t messages = 0, chunks = 0, schemas = 0, channels = 0, attachments = 0, metadata = 0;
  uint64_t input_size = 0;
  uint64_t valid_end = 0;        // input bytes that were usable
  bool input_complete = false;   // the input's data section ended cleanly (nothing was lost)
  std::string stopped_because;   // the error that ended the scan ("" when complete)
};

// Rewrites every complete record of `input` (a file cut at any offset, a killed writer's file, a file with
// a damaged summary) into a complete file `output` (chunked, indexed, with a summary). Messages of a chunk
// that is truncated or fails its CRC are lost; everything before it is kept. Throws Error only when `input`
// is not an MCAP file at all (or on I/O errors).
RecoverReport recover(const std::string& input, const std::string& output, WriterOptions options = {});
RecoverReport recover(Reader& input, const std::string& output, WriterOptions options = {});

// CRC-32 (ISO-HDLC, as the specification uses), incremental: crc32(crc32(0, a), b) == crc32(0, a+b).
uint32_t crc32(uint32_t crc, const void* data, size_t size);

}  // namespace pbd::mcap
