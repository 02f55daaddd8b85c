// `agv-station export --db FILE --run ID --out run.mcap`.
#include "server/cli/export_command.hpp"

#include <filesystem>
#include <fstream>
#include <ostream>

#include "server/core/file_paths.hpp"
#include "server/foxglove/run_export.hpp"

namespace agv {

namespace {

/// Streams the export into `path`; false (with `error`) when the file or the database fails.
bool write_file(foxglove::RunMcapExport& exporter, const std::string& path, std::string& error) {
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  if (!file) {
    error = "cannot write " + path;
    return false;
  }
  std::string chunk;
  while (exporter.next(chunk)) {
    file.write(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    if (!file) {
      error = "write failed on " + path + " (disk full?)";
      return false;
    }
  }
  file.close();
  if (!exporter.error().empty())
    error = exporter.error();
  else if (!file)
    error = "write failed on " + path;
  return error.empty();
}

}  // namespace

int run_export(const ExportCommandOptions& options, std::ostream& out, std::ostream& err) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(options.db_path, ec)) {
    err << "agv-station export: no database at " << options.db_path << "\n";
    return 2;
  }
  // Opening a store migrates it: a file that is not already a database (an empty one, or any
  // other) would be written to. Only read what starts with SQLite's header.
  if (!is_sqlite_file(options.db_path)) {
    err << "agv-station export: " << options.db_path << " is not a station database\n";
    return 2;
  }
  if (const Status writable = check_output_file(options.out_path); !writable) {
    err << "agv-station export: --out " << writable.problem().detail << "\n";
    return 2;
  }
  std::string error;
  auto store = RunStore::open(options.db_path, &error);
  if (!store) {
    err << "agv-station export: " << error << "\n";
    return 2;
  }
  foxglove::ExportOptions eo;
  eo.compression = options.zstd ? mcap::Compression::zstd : mcap::Compression::none;
  auto exporter = foxglove::RunMcapExport::open(*store, options.run_id, eo);
  if (!exporter) {
    err << "agv-station export: " << exporter.problem().detail << "\n";
    return exporter.problem().kind == Problem::Kind::not_found ? 2 : 1;
  }
  const std::string partial = options.out_path + ".partial";
  if (!write_file(**exporter, partial, error)) {
    std::filesystem::remove(partial, ec);
    err << "agv-station export: " << error << "\n";
    return 1;
  }
  std::filesystem::rename(partial, options.out_path, ec);
  if (ec) {
    std::filesystem::remove(partial, ec);
    err << "agv-station export: cannot create " << options.out_path << "\n";
    return 1;
  }
  const mcap::Statistics& s = (*exporter)->statistics();
  out << "{\"run\":\"" << options.run_id << "\",\"out\":" << nlohmann::json(options.out_path)
      << ",\"messages\":" << s.message_count << ",\"channels\":" << s.channel_count
      << ",\"chunks\":" << s.chunk_count << ",\"bytes\":" << (*exporter)->bytes_written() << "}\n";
  return 0;
}

}  // namespace agv
