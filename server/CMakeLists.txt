# server/: the ground station around the method, in parts. Each part is a sub-folder and a static
# library; agv_server_part() is the one place that says which parts a part may use. The list is
# enforced twice:
#  - at link time: a part links only the parts it names, so a call into another part is an
#    undefined symbol;
#  - at build time: server/check_layers.cmake reads every source of the part and fails the build
#    on an `#include "server/<other>/..."` of a part that is not in its DEPENDS.
# Order: a part may only use parts declared above it (docs/architecture.md draws the graph).
find_package(Boost 1.81 REQUIRED)
find_package(spdlog REQUIRED)

set(AGV_SERVER_PARTS "" CACHE INTERNAL "")

# agv_server_part(NAME name SOURCES files... [DEPENDS parts...] [LINK targets...])
function(agv_server_part)
  cmake_parse_arguments(P "" "NAME" "SOURCES;DEPENDS;LINK" ${ARGN})
  set(_target agv_server_${P_NAME})
  foreach(_dep IN LISTS P_DEPENDS)
    if(NOT _dep IN_LIST AGV_SERVER_PARTS)
      message(FATAL_ERROR "server part '${P_NAME}' depends on '${_dep}', which is not declared before it")
    endif()
  endforeach()
  list(TRANSFORM P_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/${P_NAME}/)
  add_library(${_target} STATIC ${P_SOURCES})
  add_library(agv::server_${P_NAME} ALIAS ${_target})
  target_include_directories(${_target} PUBLIC ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${_target} PUBLIC AGV_VERSION="${PROJECT_VERSION}")
  list(TRANSFORM P_DEPENDS PREPEND agv_server_ OUTPUT_VARIABLE _dep_targets)
  target_link_libraries(${_target} PUBLIC ${_dep_targets} ${P_LINK} PRIVATE agv_warnings)
  # The include check: a stamp rebuilt whenever a source of the part changes.
  set(_stamp ${CMAKE_CURRENT_BINARY_DIR}/layers/${P_NAME}.ok)
  file(GLOB_RECURSE _all CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${P_NAME}/*.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/${P_NAME}/*.hpp)
  add_custom_command(OUTPUT ${_stamp}
    COMMAND ${CMAKE_COMMAND} -DPART=${P_NAME} "-DALLOWED=${P_DEPENDS}"
            -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/${P_NAME} -DSTAMP=${_stamp}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.cmake
    DEPENDS ${_all} ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.cmake
    COMMENT "Checking the includes of server/${P_NAME}"
    VERBATIM)
  add_custom_target(${_target}_layers DEPENDS ${_stamp})
  add_dependencies(${_target} ${_target}_layers)
  set(AGV_SERVER_PARTS ${AGV_SERVER_PARTS} ${P_NAME} CACHE INTERNAL "")
endfunction()

# core: the vocabulary every part shares (clock, base64, the problem/result type, roles,
# multipart form data). No sim.
agv_server_part(NAME core SOURCES base64.cpp file_paths.cpp json_depth.cpp json_parse.cpp
  multipart.cpp role.cpp LINK nlohmann_json::nlohmann_json)

# alarms: the one alarm model (kinds, severities, the state machine) and the registry of the open
# alarms; the store keeps them, the runs raise and clear them.
agv_server_part(NAME alarms SOURCES alarm.cpp alarm_registry.cpp alarm_json.cpp DEPENDS core
  LINK nlohmann_json::nlohmann_json)

# telemetry: what a run records: the sample row and its one column list (sample.hpp), the CSV,
# the summary object.
agv_server_part(NAME telemetry SOURCES telemetry_csv.cpp run_summary.cpp
  DEPENDS core LINK agv::sim)

# scenario: the scenario file format (read, validate, write) and the leader's route on its map.
agv_server_part(NAME scenario
  SOURCES scenario_common.cpp scenario_read.cpp scenario_validate.cpp scenario_write.cpp
          station_scenario.cpp map_catalog.cpp leader_route.cpp zone_json.cpp
  DEPENDS core LINK agv::sim)

# store: SQLite (open, pragmas, migrations), runs, missions, scenarios, grids, samples, the
# named API tokens (their SHA-256 by OpenSSL's libcrypto, which libmosquitto loads anyway).
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
agv_server_part(NAME store
  SOURCES store_database.cpp store_runs.cpp store_catalog.cpp store_samples.cpp sample_writer.cpp
          sample_cursor.cpp store_alarms.cpp store_maps.cpp store_zones.cpp token_store.cpp
  DEPENDS core telemetry alarms LINK SQLiteCpp OpenSSL::Crypto)
include(${CMAKE_CURRENT_SOURCE_DIR}/store/migrations_embed.cmake)
agv_embed_migrations(agv_server_store ${PROJECT_SOURCE_DIR}/migrations)


# link: the vehicle table (Fleet) and the UDP sources, MAVLink and JSON.
agv_server_part(NAME link
  SOURCES fleet.cpp mavlink/mavlink.cpp mavlink/mavlink_messages.cpp mavlink/mavlink_signing.cpp
          mavlink/mavlink_mission.cpp mavlink/command_sender.cpp
          mavlink/mission_upload.cpp mavlink/fence_upload.cpp mavlink/source_conversions.cpp mavlink/mavlink_source.cpp
          json/json_udp.cpp json/json_source.cpp
  DEPENDS core scenario LINK agv::sim Boost::headers spdlog::spdlog Threads::Threads)

# vda5050: VDA 5050 2.0 over MQTT: the messages (structs, parse, write), the topics and headers,
# the MQTT client, and the source that feeds the Fleet and commands VDA 5050 vehicles (as the
# UDP sources of link/ do; hence link and scenario).
# The MQTT client is Eclipse Mosquitto's C library (libmosquitto), found through pkg-config.
find_package(PkgConfig REQUIRED)
pkg_check_modules(MOSQUITTO REQUIRED IMPORTED_TARGET libmosquitto)
agv_server_part(NAME vda5050
  SOURCES json_reader.cpp message_read.cpp message_write.cpp topics.cpp mqtt_client.cpp
          rolling_order.cpp formation_orders.cpp vda5050_source.cpp
  DEPENDS core scenario link
  LINK nlohmann_json::nlohmann_json PkgConfig::MOSQUITTO spdlog::spdlog Threads::Threads)

# runs: the run manager, the live loop, snapshots, the event log.
agv_server_part(NAME runs
  SOURCES run_manager.cpp run_job.cpp live_loop.cpp snapshot.cpp event_log.cpp run_alarms.cpp
          run_zones.cpp
  DEPENDS core alarms telemetry scenario store link LINK spdlog::spdlog)

# foxglove: the station in Foxglove's terms: an MCAP writer (zstd chunks, summary, index), the
# topics and their well-known schemas, the MCAP export of a stored run, the live protocol.
find_package(zstd REQUIRED)
agv_server_part(NAME foxglove SOURCES mcap_writer.cpp topics.cpp run_export.cpp live.cpp live_client.cpp
  DEPENDS core telemetry scenario store runs LINK zstd::libzstd_shared Boost::headers)
set(_schemas_cpp ${CMAKE_CURRENT_BINARY_DIR}/generated/foxglove_schemas.cpp)
file(GLOB _schema_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/foxglove/schemas/*.json)
add_custom_command(
  OUTPUT ${_schemas_cpp}
  COMMAND ${CMAKE_COMMAND} -DIN_DIR=${CMAKE_CURRENT_SOURCE_DIR}/foxglove/schemas -DOUT=${_schemas_cpp}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/foxglove/embed_schemas.cmake
  DEPENDS ${_schema_files} ${CMAKE_CURRENT_SOURCE_DIR}/foxglove/embed_schemas.cmake
  COMMENT "Embedding server/foxglove/schemas")
target_sources(agv_server_foxglove PRIVATE ${_schemas_cpp})

# api: the REST API as a pure function (request in, response out), OpenAPI compiled in.
agv_server_part(NAME api SOURCES api.cpp router.cpp views.cpp service.cpp vehicles.cpp scenarios.cpp
  missions.cpp runs.cpp telemetry.cpp events.cpp export.cpp formations.cpp maps.cpp diagnostics.cpp
  alarms.cpp stop.cpp site_maps.cpp route_preview.cpp zones.cpp auth.cpp
  DEPENDS core alarms telemetry scenario store foxglove runs)
set(_openapi_cpp ${CMAKE_CURRENT_BINARY_DIR}/generated/openapi_embedded.cpp)
add_custom_command(
  OUTPUT ${_openapi_cpp}
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/api/openapi.json -DOUT=${_openapi_cpp}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/api/embed_openapi.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/api/openapi.json ${CMAKE_CURRENT_SOURCE_DIR}/api/embed_openapi.cmake
  COMMENT "Embedding server/api/openapi.json"
  VERBATIM)
target_sources(agv_server_api PRIVATE ${_openapi_cpp})

# http: Beast and Asio (the only part that includes Beast), the WebSocket protocol, static files,
# the Foxglove WebSocket endpoint.
agv_server_part(NAME http
  SOURCES http_server.cpp ws_session.cpp ws_messages.cpp ws_protocol.cpp static_files.cpp
          foxglove_server.cpp
  DEPENDS core alarms store api runs foxglove LINK Boost::headers spdlog::spdlog)

# emulator: `agv-station vehicle`, emulated MAVLink rovers and JSON robots.
agv_server_part(NAME emulator SOURCES vehicle_command.cpp rover_model.cpp mavlink_vehicle.cpp json_vehicle.cpp
  DEPENDS core scenario link)

# cli: the sub-commands; the executable is main.cpp alone.
agv_server_part(NAME cli SOURCES serve_command.cpp simulate_command.cpp vfh_cases.cpp export_command.cpp
  token_command.cpp
  DEPENDS core telemetry scenario store foxglove link vda5050 runs api http emulator)
target_compile_definitions(agv_server_cli PRIVATE AGV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Everything at once, for tests and tools.
add_library(agv_server INTERFACE)
add_library(agv::server ALIAS agv_server)
target_link_libraries(agv_server INTERFACE agv_server_cli agv_server_vda5050)

add_executable(agv-station cli/main.cpp)
target_link_libraries(agv-station PRIVATE agv_server_cli CLI11::CLI11 agv_warnings)
set_target_properties(agv-station PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
