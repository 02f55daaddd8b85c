// MCAP writer: the file's structure record by record, chunking and its indexes, the CRCs, the
// statistics, and a sink that stops taking bytes. The cross-check against a reader that is not
// ours (npm @mcap/core) is tests/foxglove/mcap_export.test.mjs.
#include "server/foxglove/mcap_writer.hpp"

#include <gtest/gtest.h>
#include <zstd.h>

#include <boost/crc.hpp>
#include <cstring>

namespace agv::mcap {
namespace {

struct Record {
  std::uint8_t op = 0;
  std::size_t offset = 0;  ///< of the opcode, in the file
  std::string content;
};

std::uint64_t u64_at(std::string_view s, std::size_t at) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i)
    v = (v << 8) | static_cast<unsigned char>(s[at + static_cast<std::size_t>(i)]);
  return v;
}
std::uint32_t u32_at(std::string_view s, std::size_t at) {
  return static_cast<std::uint32_t>(u64_at(std::string(s.substr(at, 4)) + std::string(4, '\0'), 0));
}
std::uint32_t crc32(std::string_view s) {
  boost::crc_32_type c;
  c.process_bytes(s.data(), s.size());
  return c.checksum();
}

/// The records between the magics; fails the test on a malformed frame.
std::vector<Record> records(std::string_view file, std::size_t from = 8) {
  std::vector<Record> out;
  std::size_t at = from;
  const std::size_t end = file.size() - (from == 8 ? 8 : 0);
  while (at < end) {
    EXPECT_LE(at + 9, end);
    const std::uint64_t len = u64_at(file, at + 1);
    EXPECT_LE(at + 9 + len, end);
    out.push_back({static_cast<std::uint8_t>(file[at]), at, std::string(file.substr(at + 9, len))});
    at += 9 + len;
  }
  EXPECT_EQ(at, end);
  return out;
}

constexpr std::string_view kMagic{"\x89MCAP0\r\n", 8};

struct File {
  std::string bytes;
  Sink sink() {
    return [this](std::string_view b) {
      bytes.append(b);
      return true;
    };
  }
};

TEST(McapWriter, EmptyFileHasHeaderDataEndSummaryAndFooter) {
  File f;
  Writer w(f.sink(), {.profile = "", .library = "test", .compression = Compression::none});
  ASSERT_TRUE(w.close());
  ASSERT_GE(f.bytes.size(), 16u);
  EXPECT_EQ(f.bytes.substr(0, 8), kMagic);
  EXPECT_EQ(f.bytes.substr(f.bytes.size() - 8), kMagic);
  const auto r = records(f.bytes);
  ASSERT_GE(r.size(), 4u);
  EXPECT_EQ(r.front().op, 0x01);
  EXPECT_EQ(r.front().content, std::string("\0\0\0\0\4\0\0\0test", 12));  // profile "", library
  EXPECT_EQ(r[1].op, 0x0F);  // no chunk: Data End follows the header
  EXPECT_EQ(u32_at(r[1].content, 0), crc32(std::string_view(f.bytes).substr(0, r[1].offset)));
  EXPECT_EQ(r.back().op, 0x02);
  EXPECT_EQ(w.statistics().message_count, 0u);
  EXPECT_EQ(w.bytes_written(), f.bytes.size());
}

TEST(McapWriter, MessagesGoIntoIndexedChunksThatSplitAtTheSizeLimit) {
  File f;
  Writer w(f.sink(), {.profile = "",
                      .library = "t",
                      .compression = Compression::zstd,
                      .chunk_size_bytes = 4096,
                      .zstd_level = 3});
  const auto schema = w.add_schema("s", "jsonschema", "{}");
  const auto a = w.add_channel(schema, "/a", "json");
  const auto b = w.add_channel(schema, "/b", "json");
  EXPECT_EQ(schema, 1);
  EXPECT_EQ(a, 0);
  EXPECT_EQ(b, 1);
  const std::string payload(100, 'x');
  for (std::uint32_t i = 0; i < 200; ++i)
    ASSERT_TRUE(w.write_message(i % 3 == 0 ? b : a, i, 1000 + i, 1000 + i, payload));
  ASSERT_TRUE(w.write_metadata("run", {{"id", "r-1"}}));
  ASSERT_TRUE(w.close());

  const Statistics& s = w.statistics();
  EXPECT_EQ(s.message_count, 200u);
  EXPECT_EQ(s.channel_message_counts.at(b), 67u);
  EXPECT_EQ(s.channel_message_counts.at(a), 133u);
  EXPECT_EQ(s.message_start_time, 1000u);
  EXPECT_EQ(s.message_end_time, 1199u);
  EXPECT_GT(s.chunk_count, 4u) << "200 messages of ~130 bytes in 4 KiB chunks";
  EXPECT_EQ(s.metadata_count, 1u);

  // Every chunk decompresses to records whose CRC it states, holding the messages its message
  // indexes point at.
  std::uint64_t messages = 0;
  std::size_t chunks = 0;
  const auto top = records(f.bytes);
  for (std::size_t k = 0; k < top.size(); ++k) {
    if (top[k].op != 0x06) continue;
    ++chunks;
    const std::string& c = top[k].content;
    const std::uint64_t size = u64_at(c, 16);
    const std::uint32_t crc = u32_at(c, 24);
    const std::uint32_t name_len = u32_at(c, 28);
    EXPECT_EQ(c.substr(32, name_len), "zstd");
    const std::size_t at = 32 + name_len;
    const std::uint64_t stored = u64_at(c, at);
    std::string raw(size, '\0');
    const std::size_t n = ZSTD_decompress(raw.data(), raw.size(), c.data() + at + 8, stored);
    ASSERT_EQ(n, size);
    EXPECT_EQ(crc32(raw), crc);
    for (const Record& inner : records(raw, 0)) messages += inner.op == 0x05 ? 1 : 0;
    // The message indexes that follow: each offset is a Message record inside `raw`.
    for (std::size_t j = k + 1; j < top.size() && top[j].op == 0x07; ++j) {
      const std::string& mi = top[j].content;
      const std::uint32_t bytes = u32_at(mi, 2);
      for (std::size_t e = 0; e < bytes / 16; ++e) {
        const std::uint64_t offset = u64_at(mi, 6 + 16 * e + 8);
        ASSERT_LT(offset, raw.size());
        EXPECT_EQ(raw[offset], '\x05');
      }
    }
  }
  EXPECT_EQ(messages, 200u);
  EXPECT_EQ(chunks, s.chunk_count);
}

TEST(McapWriter, FooterCrcCoversTheSummary) {
  File f;
  Writer w(f.sink(), {.profile = "", .library = "t", .compression = Compression::none});
  w.add_channel(w.add_schema("s", "jsonschema", "{}"), "/a", "json");
  ASSERT_TRUE(w.write_message(0, 0, 5, 5, "{}"));
  ASSERT_TRUE(w.close());
  const auto top = records(f.bytes);
  const Record& footer = top.back();
  ASSERT_EQ(footer.op, 0x02);
  const std::uint64_t summary_start = u64_at(footer.content, 0);
  const std::uint64_t offsets_start = u64_at(footer.content, 8);
  EXPECT_GT(offsets_start, summary_start);
  const std::string_view covered =
      std::string_view(f.bytes).substr(summary_start, footer.offset + 9 + 16 - summary_start);
  EXPECT_EQ(u32_at(footer.content, 16), crc32(covered));
  // The summary repeats the schema and the channel, then indexes the chunk.
  std::vector<std::uint8_t> ops;
  for (const Record& r : top)
    if (r.offset >= summary_start && r.offset < offsets_start) ops.push_back(r.op);
  EXPECT_EQ(ops, (std::vector<std::uint8_t>{0x03, 0x04, 0x08, 0x0B}));
}

TEST(McapWriter, StopsWhenTheSinkRefuses) {
  std::size_t taken = 0;
  Writer w([&](std::string_view b) { return (taken += b.size()) < 200; },
           {.profile = "",
            .library = "t",
            .compression = Compression::none,
            .chunk_size_bytes = 64,
            .zstd_level = 3});
  w.add_channel(0, "/a", "json");
  bool ok = true;
  for (int i = 0; i < 20 && ok; ++i) ok = w.write_message(0, 0, 1, 1, std::string(50, 'y'));
  EXPECT_FALSE(ok);
  EXPECT_FALSE(w.ok());
  EXPECT_FALSE(w.close());
  const std::size_t after = taken;
  EXPECT_FALSE(w.write_message(0, 0, 1, 1, "z"));
  EXPECT_EQ(taken, after) << "nothing more reaches a refusing sink";
}

}  // namespace
}  // namespace agv::mcap
