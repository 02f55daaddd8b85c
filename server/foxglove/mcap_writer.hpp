#pragma once
// A streaming writer of MCAP files (format version 0): the container rosbag2 and Foxglove use for
// recordings of timestamped messages. What it writes:
//   magic, Header, data section (chunks of Schema/Channel/Message records, each chunk followed by
//   one Message Index per channel; Metadata records between chunks), Data End (with the CRC32 of
//   the data section), summary section (Schemas, Channels, Chunk Indexes, Metadata Indexes,
//   Statistics: grouped by opcode), one Summary Offset per group, Footer (with the CRC32 of the
//   summary), magic.
// Memory is one chunk plus the indexes: bytes go to the sink as each chunk fills, so a long
// recording is never built in memory. Chunks are zstd-compressed (or stored) as the options say.
// The format: docs/foxglove.md (records, field order, CRC rules).
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace agv::mcap {

/// Receives the file's bytes in order. Returns false when it cannot take more (client gone, disk
/// full): the writer then stops writing and reports !ok().
using Sink = std::function<bool(std::string_view bytes)>;

enum class Compression { none, zstd };

struct WriterOptions {
  std::string profile;  ///< Header.profile; "" = no well-known profile
  std::string library = "agv-station";
  Compression compression = Compression::zstd;
  /// A chunk is closed once its uncompressed records reach this size [bytes]. 1 MiB keeps a
  /// seek cheap and is what the reference writers default to.
  std::size_t chunk_size_bytes = std::size_t{1} << 20;
  int zstd_level = 3;  ///< zstd's default level: fast, and most of the ratio
};

/// What the summary's Statistics record says; kept while writing.
struct Statistics {
  std::uint64_t message_count = 0;
  std::uint16_t schema_count = 0;
  std::uint32_t channel_count = 0;
  std::uint32_t metadata_count = 0;
  std::uint32_t chunk_count = 0;
  std::uint64_t message_start_time = 0;  ///< [ns] earliest log_time; 0 without messages
  std::uint64_t message_end_time = 0;    ///< [ns] latest log_time; 0 without messages
  std::map<std::uint16_t, std::uint64_t> channel_message_counts;
};

using StringMap = std::map<std::string, std::string>;

class Writer {
 public:
  /// Writes the magic and the Header at once.
  Writer(Sink sink, WriterOptions options = {});
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// A schema (e.g. a JSON Schema, encoding "jsonschema"); ids count from 1.
  std::uint16_t add_schema(std::string_view name, std::string_view encoding, std::string_view data);
  /// A channel on `topic` whose messages follow schema `schema_id` (0 = none); ids from 0.
  std::uint16_t add_channel(std::uint16_t schema_id, std::string_view topic,
                            std::string_view message_encoding, const StringMap& metadata = {});
  /// One message; log_time and publish_time in ns. Returns ok().
  bool write_message(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time_ns,
                     std::uint64_t publish_time_ns, std::string_view data);
  /// A named set of key/value pairs (e.g. the run's configuration), written between chunks.
  bool write_metadata(std::string_view name, const StringMap& metadata);
  /// Ends the file: the last chunk, Data End, summary, summary offsets, Footer, magic. Once.
  bool close();

  bool ok() const;  ///< false once the sink refused bytes
  std::uint64_t bytes_written() const;
  const Statistics& statistics() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace agv::mcap
