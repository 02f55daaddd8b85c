#pragma once
// `agv-station export`: one stored run as an MCAP file (the same channels as the live Foxglove
// endpoint), for Foxglove, Lichtblick and every other MCAP tool.
#include <iosfwd>
#include <string>

namespace agv {

struct ExportCommandOptions {
  std::string db_path;  ///< the station's database (must exist)
  std::string run_id;
  std::string out_path;  ///< written as <out>.partial, renamed when complete
  bool zstd = true;      ///< false: chunks stored uncompressed
};

/// 0: written; 1: the database or the file failed midway (nothing is left at out_path);
/// 2: bad input (no database at db_path, unknown run). Messages go to `err`, one line each.
int run_export(const ExportCommandOptions& options, std::ostream& out, std::ostream& err);

}  // namespace agv
