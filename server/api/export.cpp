// GET /runs/{id}/export.mcap: a stored run as an MCAP file, streamed while it is written.
#include "server/api/handlers.hpp"
#include "server/foxglove/run_export.hpp"

namespace agv::api {

ApiResponse get_run_mcap(const ApiServices& api, const RequestContext& request) {
  foxglove::ExportOptions options;
  const std::string compression = request.query_value("compression").value_or("zstd");
  if (compression == "none") {
    options.compression = mcap::Compression::none;
  } else if (compression != "zstd") {
    return bad_request("compression must be zstd or none");
  }
  auto opened = foxglove::RunMcapExport::open(api.store, request.param(0), options);
  if (!opened) return not_found(opened.problem().detail);
  std::shared_ptr<foxglove::RunMcapExport> exporter = std::move(*opened);
  ApiResponse r;
  r.headers.emplace_back("Content-Type", "application/octet-stream");
  r.headers.emplace_back("Content-Disposition",
                         "attachment; filename=\"" + request.param(0) + ".mcap\"");
  r.stream = [exporter](std::string& chunk) { return exporter->next(chunk); };
  return r;
}

}  // namespace agv::api
