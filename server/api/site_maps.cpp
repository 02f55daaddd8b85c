// The site maps over REST: PUT /maps/{name} (a map_server YAML and its image, checked by the map
// reader before anything is stored), GET /maps (stored and file maps: name, size, resolution),
// GET /maps/{name} (metadata) and GET /maps/{name}/image.pgm (the grid as a PGM: occupied 0,
// free 254, unknown 205, map_server's colours, row 0 = the top). Names resolve as a scenario's
// "world": {"map": ...} does (server/scenario/map_catalog.hpp).
#include <algorithm>
#include <cstdint>
#include <utility>
#include <vector>

#include "server/api/site_maps.hpp"

#include "server/api/handlers.hpp"
#include "server/core/base64.hpp"
#include "server/core/multipart.hpp"
#include "server/scenario/map_catalog.hpp"
#include "server/store/run_store.hpp"

namespace agv::api {

using json = nlohmann::json;

namespace {

/// The map's facts as the list and GET /maps/{name} answer them, from a SiteMap or a stored
/// MapRecord (the same member names).
template <class Map>
json map_json(const std::string& name, const Map& m, const std::string& source) {
  return {{"name", name},
          {"source", source},
          {"width", m.width},
          {"height", m.height},
          {"resolution_m", m.resolution_m},
          {"origin", {m.origin_x_m, m.origin_y_m}},
          {"size_m", {m.width * m.resolution_m, m.height * m.resolution_m}},
          {"image", std::string(kApiPrefix) + "/maps/" + name + "/image.pgm"}};
}

ApiResponse invalid_at(const std::string& pointer, const std::string& detail) {
  return unprocessable({Issue{pointer, detail}});
}

/// The body's string member `key`, or the 422 naming it.
Result<std::string> string_member(const json& body, const char* key) {
  const auto it = body.find(key);
  if (it == body.end() || !it->is_string())
    return Problem::of(Problem::Kind::invalid, "bad map upload",
                       {Issue{std::string("/") + key, "must be a string"}});
  return it->get<std::string>();
}

/// What an upload carries, from either body form: `{"yaml", "image_base64"}` JSON, or
/// multipart/form-data with the parts `yaml` and `image` (the image's raw bytes).
struct MapUpload {
  std::string yaml;
  std::vector<std::uint8_t> image;  ///< moved into the stored record: one copy of the bytes
  std::string image_pointer;  ///< where the image's problems are named: /image_base64 or /image
};

Result<MapUpload> json_upload(const std::string& text) {
  Result<json> body = parse_body(text);
  if (!body) return body.problem();
  if (!body->is_object())
    return Problem::of(Problem::Kind::invalid, "bad map upload",
                       {Issue{"", "must be an object {yaml, image_base64}"}});
  Result<std::string> yaml = string_member(*body, "yaml");
  if (!yaml) return yaml.problem();
  Result<std::string> encoded = string_member(*body, "image_base64");
  if (!encoded) return encoded.problem();
  std::optional<std::string> image = base64_decode(*encoded);
  if (!image)
    return Problem::of(Problem::Kind::invalid, "bad map upload",
                       {Issue{"/image_base64", "is not base64 (RFC 4648 section 4)"}});
  return MapUpload{std::move(yaml).value(), {image->begin(), image->end()}, "/image_base64"};
}

Result<MapUpload> multipart_upload(const std::string& content_type, const std::string& text) {
  Result<std::string> boundary = multipart_boundary(content_type);
  if (!boundary) return boundary.problem();
  Result<std::vector<FormPart>> parts = parse_multipart(text, *boundary);
  if (!parts) return parts.problem();
  std::vector<Issue> issues;
  for (const FormPart& p : *parts)
    if (p.name != "yaml" && p.name != "image")
      issues.push_back({"/" + p.name, "unknown part (a map upload has 'yaml' and 'image')"});
  const FormPart* yaml = find_part(*parts, "yaml");
  const FormPart* image = find_part(*parts, "image");
  if (yaml == nullptr) issues.push_back({"/yaml", "the part is missing"});
  if (image == nullptr) issues.push_back({"/image", "the part is missing"});
  if (!issues.empty()) return Problem::of(Problem::Kind::invalid, "bad map upload", issues);
  return MapUpload{std::string(yaml->data), {image->data.begin(), image->data.end()}, "/image"};
}

Result<MapUpload> read_upload(const RequestContext& request) {
  const std::string content_type = request.header("content-type").value_or("");
  if (content_type.rfind("multipart/", 0) == 0)
    return multipart_upload(content_type, request.body());
  return json_upload(request.body());
}

/// Where a reader's MapError lies in the upload: a YAML key at /yaml/<key> (the YAML as a whole
/// at /yaml), the image's bytes at the upload's image pointer.
std::string upload_pointer(const MapError& e, const MapUpload& upload, bool image_stage) {
  if (image_stage && e.field == "/image") return upload.image_pointer;
  return "/yaml" + e.field;
}

std::string pgm_of(const SiteMap& m) {
  std::string out = "P5\n" + std::to_string(m.width) + " " + std::to_string(m.height) + "\n255\n";
  out.reserve(out.size() + m.cells.size());
  for (int iy = m.height - 1; iy >= 0; --iy)
    for (int ix = 0; ix < m.width; ++ix) {
      const SiteCell c = m.at(ix, iy);
      out.push_back(static_cast<char>(c == SiteCell::occupied ? 0
                                      : c == SiteCell::free   ? 254
                                                              : 205));
    }
  return out;
}

}  // namespace

ApiResponse put_map(const ApiServices& api, const RequestContext& request) {
  const std::string& name = request.param(0);
  if (!valid_map_name(name) || name == "occupancy")
    return invalid_at(
        "", "'" + name + "' is not a map name (1 to 64 of A-Z a-z 0-9 _ -, not 'occupancy')");
  Result<MapUpload> upload = read_upload(request);
  if (!upload) return respond(upload.problem());
  const MapResult<MapMetadata> meta = parse_map_metadata(upload->yaml);
  if (!meta.ok())
    return invalid_at(upload_pointer(meta.error(), *upload, false), meta.error().message);
  const MapResult<SiteMap> map = decode_map_image(meta.value(), upload->image);
  if (!map.ok()) return invalid_at(upload_pointer(map.error(), *upload, true), map.error().message);
  const SiteMap& m = map.value();
  MapRecord rec;
  rec.name = name;
  rec.yaml = std::move(upload->yaml);
  rec.image = std::move(upload->image);
  rec.width = m.width;
  rec.height = m.height;
  rec.resolution_m = m.resolution_m;
  rec.origin_x_m = m.origin_x_m;
  rec.origin_y_m = m.origin_y_m;
  const Result<bool> created = api.store.put_map(rec);
  if (!created) return respond(created.problem());
  map_catalog().forget(name);
  ApiResponse r = json_response(*created ? 201 : 200, map_json(name, m, "stored"));
  r.headers.emplace_back("Location", std::string(kApiPrefix) + "/maps/" + name);
  return r;
}

ApiResponse list_maps(const ApiServices& api, const RequestContext&) {
  json list = json::array();
  std::vector<std::string> seen;
  const Result<std::vector<MapRecord>> stored = api.store.list_maps();
  if (!stored) return respond(stored.problem());
  for (const MapRecord& m : *stored) {
    seen.push_back(m.name);
    list.push_back(map_json(m.name, m, "stored"));
  }
  for (const std::string& name : map_catalog().file_map_names()) {
    if (std::find(seen.begin(), seen.end(), name) != seen.end()) continue;  // stored wins
    auto map = map_catalog().find(name);
    if (map) list.push_back(map_json(name, **map, "file"));
  }
  return json_response(200, {{"maps", list}});
}

namespace {

/// The map a GET names, and whether it is stored.
Result<std::pair<std::shared_ptr<const SiteMap>, bool>> find_map(const ApiServices& api,
                                                                 const std::string& name) {
  auto map = map_catalog().find(name);
  if (!map)
    return map.problem().kind == Problem::Kind::invalid
               ? Problem::of(Problem::Kind::not_found, map.problem().detail)
               : map.problem();
  const auto stored = api.store.get_map(name);
  return std::pair{*map, stored && stored->has_value()};
}

}  // namespace

ApiResponse get_map(const ApiServices& api, const RequestContext& request) {
  const std::string& name = request.param(0);
  auto found = find_map(api, name);
  if (!found) return respond(found.problem());
  return json_response(200, map_json(name, *found->first, found->second ? "stored" : "file"));
}

ApiResponse get_map_image(const ApiServices& api, const RequestContext& request) {
  auto found = find_map(api, request.param(0));
  if (!found) return respond(found.problem());
  ApiResponse r;
  r.status = 200;
  r.headers.emplace_back("Content-Type", "image/x-portable-graymap");
  r.headers.emplace_back("Cache-Control", "no-cache");
  r.body = pgm_of(*found->first);
  return r;
}

}  // namespace agv::api

namespace agv {

void install_stored_map_lookup(RunStore& store) {
  map_catalog().set_stored_lookup(
      [&store](const std::string& name) -> Result<std::optional<std::shared_ptr<const SiteMap>>> {
        const Result<std::optional<MapRecord>> rec = store.get_map(name);
        if (!rec) return rec.problem();
        if (!rec->has_value()) return std::optional<std::shared_ptr<const SiteMap>>{};
        const MapRecord& m = **rec;
        MapResult<SiteMap> map = parse_site_map(m.yaml, m.image);
        if (!map.ok())
          return Problem::of(Problem::Kind::invalid,
                             "stored map '" + name + "': " + map.error().message);
        return std::optional<std::shared_ptr<const SiteMap>>{
            std::make_shared<const SiteMap>(std::move(map).value())};
      });
}

void clear_stored_map_lookup() { map_catalog().set_stored_lookup({}); }

}  // namespace agv
