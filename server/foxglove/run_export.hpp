#pragma once
// A stored run as an MCAP file, produced piece by piece: each next() reads one batch of samples
// from the store and returns the bytes they became, so a long run's export is streamed (to an
// HTTP response or a file) and never built in memory. The channels and schemas are those of the
// live Foxglove endpoint (topics.hpp); the run's configuration snapshot and summary are MCAP
// metadata; its events are a log channel; its final occupancy grid is one grid message at the
// end. docs/foxglove.md lists every topic.
#include <cstddef>
#include <memory>
#include <optional>
#include <string>

#include "server/core/result.hpp"
#include "server/foxglove/mcap_writer.hpp"
#include "server/store/run_store.hpp"
#include "sim/scenario.hpp"

namespace agv::foxglove {

struct ExportOptions {
  mcap::Compression compression = mcap::Compression::zstd;
  std::size_t chunk_size_bytes = std::size_t{1} << 20;  ///< MCAP chunk, uncompressed [bytes]
  std::size_t batch_rows = 4000;                        ///< samples read per next()
};

/// The scenario a stored run ran (its configuration snapshot, mission included); nullopt when
/// the snapshot holds none that reads.
std::optional<Scenario> run_scenario(const RunRecord& run);

class RunMcapExport {
 public:
  /// not_found for an unknown run; unavailable when the store cannot be read.
  static Result<std::unique_ptr<RunMcapExport>> open(RunStore& store, const std::string& run_id,
                                                     const ExportOptions& options = {});
  ~RunMcapExport();
  RunMcapExport(const RunMcapExport&) = delete;
  RunMcapExport& operator=(const RunMcapExport&) = delete;

  /// Replaces `chunk` with the file's next bytes. Returns false, with `chunk` empty, once the
  /// file is complete or the export failed (then error() says why and the file is truncated).
  bool next(std::string& chunk);
  const std::string& error() const;
  const mcap::Statistics& statistics() const;  ///< so far; final after the last next()
  std::uint64_t bytes_written() const;

 private:
  struct Impl;
  explicit RunMcapExport(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace agv::foxglove
