// The MCAP writer: record encoding (little-endian integers, uint32-prefixed strings and maps),
// chunking with per-channel message indexes, and the summary that lets a reader seek.
#include "server/foxglove/mcap_writer.hpp"

#include <zstd.h>

#include <boost/crc.hpp>
#include <stdexcept>

namespace agv::mcap {
namespace {

// Record opcodes of MCAP version 0.
enum Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

constexpr std::string_view kMagic{"\x89MCAP0\r\n", 8};

/// Appends MCAP's serialisations to a byte string.
class Bytes {
 public:
  std::string& str() { return s_; }
  void u8(std::uint8_t v) { s_.push_back(static_cast<char>(v)); }
  void u16(std::uint16_t v) { le(v, 2); }
  void u32(std::uint32_t v) { le(v, 4); }
  void u64(std::uint64_t v) { le(v, 8); }
  void raw(std::string_view b) { s_.append(b); }
  void str(std::string_view b) {
    u32(static_cast<std::uint32_t>(b.size()));
    raw(b);
  }
  void map(const StringMap& m) {
    std::uint64_t n = 0;
    for (const auto& [k, v] : m) n += 8 + k.size() + v.size();
    u32(static_cast<std::uint32_t>(n));
    for (const auto& [k, v] : m) {
      str(k);
      str(v);
    }
  }
  void id_offset_map(const std::map<std::uint16_t, std::uint64_t>& m) {
    u32(static_cast<std::uint32_t>(m.size() * 10));
    for (const auto& [k, v] : m) {
      u16(k);
      u64(v);
    }
  }

 private:
  void le(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) s_.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
  }
  std::string s_;
};

/// One whole record: opcode, uint64 content length, content.
std::string record(std::uint8_t op, std::string_view content) {
  Bytes b;
  b.u8(op);
  b.u64(content.size());
  b.raw(content);
  return std::move(b.str());
}

std::uint32_t crc32_of(std::string_view bytes) {
  boost::crc_32_type crc;
  crc.process_bytes(bytes.data(), bytes.size());
  return crc.checksum();
}

struct ChunkIndex {
  std::uint64_t start_time = 0;
  std::uint64_t end_time = 0;
  std::uint64_t offset = 0;
  std::uint64_t length = 0;
  std::map<std::uint16_t, std::uint64_t> message_index_offsets;
  std::uint64_t message_index_length = 0;
  std::string compression;
  std::uint64_t compressed_size = 0;
  std::uint64_t uncompressed_size = 0;
};

struct MetadataIndex {
  std::uint64_t offset = 0;
  std::uint64_t length = 0;
  std::string name;
};

}  // namespace

struct Writer::Impl {
  Sink sink;
  WriterOptions options;
  bool ok = true;
  bool closed = false;
  std::uint64_t position = 0;
  boost::crc_32_type crc;  ///< of the data section, then (reset) of the summary

  std::string chunk;  ///< the open chunk's uncompressed records
  std::uint64_t chunk_start_time = 0;
  std::uint64_t chunk_end_time = 0;
  bool chunk_has_messages = false;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_messages;

  std::vector<std::string> schemas;   ///< Schema record contents, for the summary
  std::vector<std::string> channels;  ///< Channel record contents, for the summary
  std::vector<ChunkIndex> chunk_indexes;
  std::vector<MetadataIndex> metadata_indexes;
  Statistics stats;
  ZSTD_CCtx* zstd = nullptr;

  void emit(std::string_view bytes) {
    if (!ok || bytes.empty()) return;
    crc.process_bytes(bytes.data(), bytes.size());
    position += bytes.size();
    ok = sink(bytes);
  }

  std::string compress(const std::string& records) {
    if (zstd == nullptr) zstd = ZSTD_createCCtx();
    std::string out(ZSTD_compressBound(records.size()), '\0');
    const std::size_t n = ZSTD_compressCCtx(zstd, out.data(), out.size(), records.data(),
                                            records.size(), options.zstd_level);
    if (ZSTD_isError(n) != 0u) throw std::runtime_error(ZSTD_getErrorName(n));
    out.resize(n);
    return out;
  }

  void flush_chunk();
  void write_message_indexes(ChunkIndex& index);
  void write_summary();
};

void Writer::Impl::flush_chunk() {
  if (chunk.empty()) return;
  ChunkIndex index;
  index.start_time = chunk_has_messages ? chunk_start_time : 0;
  index.end_time = chunk_has_messages ? chunk_end_time : 0;
  index.uncompressed_size = chunk.size();
  const bool zstd_on = options.compression == Compression::zstd;
  index.compression = zstd_on ? "zstd" : "";
  const std::string stored = zstd_on ? compress(chunk) : std::string{};
  const std::string_view records = zstd_on ? std::string_view{stored} : std::string_view{chunk};
  index.compressed_size = records.size();

  Bytes head;  // the chunk record up to its records' bytes, which follow unchanged
  head.u8(kChunk);
  head.u64(8 + 8 + 8 + 4 + 4 + index.compression.size() + 8 + records.size());
  head.u64(index.start_time);
  head.u64(index.end_time);
  head.u64(chunk.size());
  head.u32(crc32_of(chunk));
  head.str(index.compression);
  head.u64(records.size());
  index.offset = position;
  emit(head.str());
  emit(records);
  index.length = position - index.offset;
  write_message_indexes(index);
  chunk_indexes.push_back(std::move(index));
  ++stats.chunk_count;
  chunk.clear();
  chunk_messages.clear();
  chunk_has_messages = false;
}

void Writer::Impl::write_message_indexes(ChunkIndex& index) {
  const std::uint64_t first = position;
  for (const auto& [channel, entries] : chunk_messages) {
    Bytes b;
    b.u16(channel);
    b.u32(static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [time, offset] : entries) {
      b.u64(time);
      b.u64(offset);
    }
    index.message_index_offsets[channel] = position;
    emit(record(kMessageIndex, b.str()));
  }
  index.message_index_length = position - first;
}

void Writer::Impl::write_summary() {
  struct Group {
    std::uint8_t op;
    std::uint64_t start;
    std::uint64_t length;
  };
  std::vector<Group> groups;
  const auto group = [&](std::uint8_t op, const std::vector<std::string>& contents) {
    if (contents.empty()) return;
    const std::uint64_t start = position;
    for (const std::string& c : contents) emit(record(op, c));
    groups.push_back({op, start, position - start});
  };
  std::vector<std::string> chunk_records;
  for (const ChunkIndex& c : chunk_indexes) {
    Bytes b;
    b.u64(c.start_time);
    b.u64(c.end_time);
    b.u64(c.offset);
    b.u64(c.length);
    b.id_offset_map(c.message_index_offsets);
    b.u64(c.message_index_length);
    b.str(c.compression);
    b.u64(c.compressed_size);
    b.u64(c.uncompressed_size);
    chunk_records.push_back(std::move(b.str()));
  }
  std::vector<std::string> metadata_records;
  for (const MetadataIndex& m : metadata_indexes) {
    Bytes b;
    b.u64(m.offset);
    b.u64(m.length);
    b.str(m.name);
    metadata_records.push_back(std::move(b.str()));
  }
  Bytes st;
  st.u64(stats.message_count);
  st.u16(stats.schema_count);
  st.u32(stats.channel_count);
  st.u32(0);  // attachments: none are written
  st.u32(stats.metadata_count);
  st.u32(stats.chunk_count);
  st.u64(stats.message_start_time);
  st.u64(stats.message_end_time);
  st.id_offset_map(stats.channel_message_counts);

  group(kSchema, schemas);
  group(kChannel, channels);
  group(kChunkIndex, chunk_records);
  group(kMetadataIndex, metadata_records);
  group(kStatistics, {std::move(st.str())});
  const std::uint64_t offsets_start = position;
  for (const Group& g : groups) {
    Bytes b;
    b.u8(g.op);
    b.u64(g.start);
    b.u64(g.length);
    emit(record(kSummaryOffset, b.str()));
  }
  // The summary starts at the first group; its CRC runs on into the footer's first two fields.
  Bytes footer;
  footer.u8(kFooter);
  footer.u64(20);
  footer.u64(groups.empty() ? 0 : groups.front().start);
  footer.u64(groups.empty() ? 0 : offsets_start);
  emit(footer.str());
  Bytes tail;
  tail.u32(crc.checksum());
  emit(tail.str());
}

Writer::Writer(Sink sink, WriterOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->sink = std::move(sink);
  impl_->options = std::move(options);
  impl_->emit(kMagic);
  Bytes h;
  h.str(impl_->options.profile);
  h.str(impl_->options.library);
  impl_->emit(record(kHeader, h.str()));
}

Writer::~Writer() {
  if (impl_->zstd != nullptr) ZSTD_freeCCtx(impl_->zstd);
}

std::uint16_t Writer::add_schema(std::string_view name, std::string_view encoding,
                                 std::string_view data) {
  const auto id = static_cast<std::uint16_t>(impl_->schemas.size() + 1);
  Bytes b;
  b.u16(id);
  b.str(name);
  b.str(encoding);
  b.str(data);
  impl_->chunk.append(record(kSchema, b.str()));
  impl_->schemas.push_back(std::move(b.str()));
  impl_->stats.schema_count = id;
  return id;
}

std::uint16_t Writer::add_channel(std::uint16_t schema_id, std::string_view topic,
                                  std::string_view message_encoding, const StringMap& metadata) {
  const auto id = static_cast<std::uint16_t>(impl_->channels.size());
  Bytes b;
  b.u16(id);
  b.u16(schema_id);
  b.str(topic);
  b.str(message_encoding);
  b.map(metadata);
  impl_->chunk.append(record(kChannel, b.str()));
  impl_->channels.push_back(std::move(b.str()));
  impl_->stats.channel_count = static_cast<std::uint32_t>(impl_->channels.size());
  impl_->stats.channel_message_counts[id] = 0;
  return id;
}

bool Writer::write_message(std::uint16_t channel_id, std::uint32_t sequence,
                           std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
                           std::string_view data) {
  Impl& m = *impl_;
  if (!m.ok || m.closed) return false;
  m.chunk_messages[channel_id].emplace_back(log_time_ns, m.chunk.size());
  Bytes b;
  b.u8(kMessage);
  b.u64(2 + 4 + 8 + 8 + data.size());
  b.u16(channel_id);
  b.u32(sequence);
  b.u64(log_time_ns);
  b.u64(publish_time_ns);
  m.chunk.append(b.str());
  m.chunk.append(data);
  if (!m.chunk_has_messages || log_time_ns < m.chunk_start_time) m.chunk_start_time = log_time_ns;
  if (!m.chunk_has_messages || log_time_ns > m.chunk_end_time) m.chunk_end_time = log_time_ns;
  m.chunk_has_messages = true;
  Statistics& s = m.stats;
  if (s.message_count == 0 || log_time_ns < s.message_start_time)
    s.message_start_time = log_time_ns;
  if (s.message_count == 0 || log_time_ns > s.message_end_time) s.message_end_time = log_time_ns;
  ++s.message_count;
  ++s.channel_message_counts[channel_id];
  if (m.chunk.size() >= m.options.chunk_size_bytes) m.flush_chunk();
  return m.ok;
}

bool Writer::write_metadata(std::string_view name, const StringMap& metadata) {
  Impl& m = *impl_;
  if (!m.ok || m.closed) return false;
  m.flush_chunk();  // Metadata records stand between chunks, not inside one
  Bytes b;
  b.str(name);
  b.map(metadata);
  const std::uint64_t offset = m.position;
  m.emit(record(kMetadata, b.str()));
  m.metadata_indexes.push_back({offset, m.position - offset, std::string{name}});
  ++m.stats.metadata_count;
  return m.ok;
}

bool Writer::close() {
  Impl& m = *impl_;
  if (m.closed) return m.ok;
  m.closed = true;
  m.flush_chunk();
  Bytes end;
  end.u32(m.crc.checksum());  // the data section: every byte before the Data End record
  m.emit(record(kDataEnd, end.str()));
  m.crc.reset();
  m.write_summary();
  m.emit(kMagic);
  return m.ok;
}

bool Writer::ok() const { return impl_->ok; }
std::uint64_t Writer::bytes_written() const { return impl_->position; }
const Statistics& Writer::statistics() const { return impl_->stats; }

}  // namespace agv::mcap
