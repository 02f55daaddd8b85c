find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per library folder; tests/server/ mirrors the server's parts. Files are
# listed (not globbed) so that a file in a new sub-folder cannot be silently left out.
set(AGV_TESTS_control
  control/test_formation.cpp control/test_guidance.cpp control/test_kinematics.cpp
  control/test_neighbour_grid.cpp control/test_repulsion.cpp control/test_smc.cpp
  control/test_vfh.cpp control/test_param_range.cpp control/test_motion_quality.cpp
  control/test_route_planner.cpp control/test_recovery.cpp control/test_latency.cpp
  control/test_zones.cpp control/test_assignment.cpp)
set(AGV_TESTS_sim
  sim/test_occupancy_grid.cpp sim/test_simulator.cpp sim/test_simulator_external.cpp
  sim/test_world.cpp sim/test_site_map.cpp sim/test_site_map_errors.cpp
  sim/test_site_map_octomap.cpp sim/test_sim_map.cpp sim/test_sim_zones.cpp
  sim/test_worker_pool.cpp sim/test_grid_parallel.cpp)
set(AGV_TESTS_server
  server/core/test_base64.cpp server/core/test_result.cpp server/core/test_json_depth.cpp
  server/core/test_multipart.cpp
  server/scenario/test_scenario_loader.cpp server/scenario/test_scenario_errors.cpp
  server/scenario/test_scenario_sources.cpp
  server/scenario/test_scenarios.cpp server/scenario/test_scenario_placement.cpp
  server/scenario/test_thread_count.cpp
  server/alarms/test_alarms.cpp
  server/scenario/test_scenario_map.cpp server/scenario/test_leader_route.cpp
  server/store/test_store_database.cpp server/store/test_run_store.cpp
  server/store/test_sample_writer.cpp server/store/test_sample_cursor.cpp server/store/test_store_alarms.cpp
  server/store/test_store_permissions.cpp server/store/test_store_crash.cpp
  server/telemetry/test_run_summary.cpp
  server/foxglove/test_mcap_writer.cpp server/foxglove/test_live.cpp
  server/link/test_fleet.cpp server/link/test_json_source.cpp server/link/test_json_udp.cpp
  server/link/test_mavlink.cpp server/link/test_mavlink_mission.cpp
  server/link/test_mavlink_source.cpp
  server/link/test_mavlink_source_missions.cpp server/link/test_mavlink_source_emulator.cpp
  server/link/test_command_sender.cpp server/link/test_mission_upload.cpp
  server/link/test_fence_upload.cpp
  server/runs/test_fleet_runs.cpp server/runs/test_run_vehicle_errors.cpp
  server/runs/test_event_log.cpp
  server/api/test_api.cpp server/api/test_router.cpp server/api/test_formations.cpp
  server/api/test_alarms_api.cpp server/api/test_roles_api.cpp
  server/api/test_site_maps.cpp server/api/test_route_preview.cpp server/api/test_zones_api.cpp
  server/http/test_http_e2e.cpp server/http/test_http_limits.cpp
  server/cli/test_cli.cpp server/cli/test_cli_sweep.cpp server/cli/test_vfh_cases.cpp
  server/vda5050/test_vda5050_messages.cpp server/vda5050/test_mqtt_client.cpp
  server/vda5050/test_rolling_order.cpp server/vda5050/test_vda5050_source.cpp
  server/vda5050/test_formation_orders.cpp
  server/test_layers.cpp server/test_hostile_inputs.cpp)
# Test data lives in the repository (tests/data/): a clone alone builds and passes.
foreach(area control sim server)
  add_executable(agv_${area}_tests ${AGV_TESTS_${area}})
  target_link_libraries(agv_${area}_tests PRIVATE agv::${area} agv::server GTest::gtest_main
    agv_warnings)
  target_compile_definitions(agv_${area}_tests PRIVATE
    AGV_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    AGV_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    AGV_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/sim/scenarios"
    AGV_BINARY="$<TARGET_FILE:agv-station>"
    AGV_CMAKE="${CMAKE_COMMAND}")
  add_dependencies(agv_${area}_tests agv-station)  # some tests run the executable
  gtest_discover_tests(agv_${area}_tests DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS ${area})
endforeach()
# The site map tests write PNG and BMP images with stb_image_write (sim/CMakeLists.txt's agv_stb).
target_link_libraries(agv_sim_tests PRIVATE agv_stb)

if(AGV_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(agv_bench
    bench/bench_formation.cpp bench/bench_grid.cpp bench/bench_mavlink.cpp
    bench/bench_repulsion.cpp bench/bench_run_store.cpp bench/bench_sim.cpp bench/bench_vfh.cpp
    bench/bench_site_map.cpp)
  target_link_libraries(agv_bench PRIVATE agv::server benchmark::benchmark_main agv_warnings)
  # bench_site_map loads the 300 m x 200 m site at 5 cm (24 MB, too big to check in), drawn here
  # by the generator of the shipped warehouse map.
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  set(AGV_SITE_MAP_DIR ${CMAKE_CURRENT_BINARY_DIR}/site_map)
  set(_generator ${PROJECT_SOURCE_DIR}/sim/scenarios/maps/make_warehouse.py)
  add_custom_command(OUTPUT ${AGV_SITE_MAP_DIR}/site.yaml ${AGV_SITE_MAP_DIR}/site.pgm
    COMMAND Python3::Interpreter ${_generator} --width 300 --height 200 --name site
      --out ${AGV_SITE_MAP_DIR}
    DEPENDS ${_generator} COMMENT "Drawing the 300 m x 200 m site map of bench_site_map")
  add_custom_target(agv_bench_site_map DEPENDS ${AGV_SITE_MAP_DIR}/site.yaml)
  add_dependencies(agv_bench agv_bench_site_map)
  target_compile_definitions(agv_bench PRIVATE
    AGV_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    AGV_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/sim/scenarios"
    AGV_SITE_MAP_DIR="${AGV_SITE_MAP_DIR}")
  # The route planner's benchmark needs only agv::control: its own target builds without the
  # server.
  add_executable(agv_bench_route_planner bench/bench_route_planner.cpp)
  target_link_libraries(agv_bench_route_planner PRIVATE agv::control benchmark::benchmark_main
    agv_warnings)
endif()

# Browser test of the dashboard (web/): node + playwright-core (npm ci from package-lock.json)
# driving Debian's chromium, all installed by .ci/deps and .ci/test. Registered always: without
# node, playwright-core or chromium it fails with a message saying what is missing.
find_program(AGV_NODE node)
if(NOT AGV_NODE)
  set(AGV_NODE node)
endif()
add_test(NAME web.dashboard
  COMMAND ${AGV_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/web/dashboard.test.mjs
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(web.dashboard PROPERTIES LABELS web TIMEOUT 180 RUN_SERIAL TRUE
  ENVIRONMENT "AGV_BINARY=$<TARGET_FILE:agv-station>;AGV_WEB_ARTIFACTS=${PROJECT_BINARY_DIR}/web-artifacts")
# The site on the dashboard: an uploaded map, the route preview, clicked waypoints, a run on it.
add_test(NAME web.site
  COMMAND ${AGV_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/web/site.test.mjs
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(web.site PROPERTIES LABELS web TIMEOUT 60 RUN_SERIAL TRUE
  ENVIRONMENT "AGV_BINARY=$<TARGET_FILE:agv-station>;AGV_WEB_ARTIFACTS=${PROJECT_BINARY_DIR}/web-artifacts")

# The zones on the dashboard: drawn, saved, listed, edited, streamed and deleted.
add_test(NAME web.zones
  COMMAND ${AGV_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/web/zones.test.mjs
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(web.zones PROPERTIES LABELS web TIMEOUT 90 RUN_SERIAL TRUE
  ENVIRONMENT "AGV_BINARY=$<TARGET_FILE:agv-station>;AGV_WEB_ARTIFACTS=${PROJECT_BINARY_DIR}/web-artifacts")

# Cross-check of our MAVLink codec against node-mavlink (npm ci from package-lock.json), label
# interop. The tool is test-only: it drives server/link/mavlink/mavlink.cpp with JSON lines.
# Load client for tests/load/udp_latency.sh CLIENT=cpp (not a test).
add_executable(udp_latency_client load/udp_latency_client.cpp)
target_link_libraries(udp_latency_client PRIVATE agv::server agv_warnings)
add_executable(mavlink_interop_tool interop/mavlink_interop_tool.cpp)
target_link_libraries(mavlink_interop_tool PRIVATE agv::server agv_warnings)
add_test(NAME interop.mavlink
  COMMAND ${AGV_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/interop/mavlink_interop.test.mjs
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(interop.mavlink PROPERTIES LABELS interop TIMEOUT 60
  ENVIRONMENT "AGV_MAVLINK_TOOL=$<TARGET_FILE:mavlink_interop_tool>")

# VDA 5050: npm vda-5050-lib's vehicles and master control over a real broker (mosquitto on a
# loopback port, tests/vda5050/broker.mjs) against our parsers and writers (the test-only
# vda5050_tool), every message we write validated against vda-5050-cli's 2.0 JSON schemas;
# label vda5050.
# Load tool for tests/load/vda5050_rate.sh (not a test).
add_executable(vda5050_rate load/vda5050_rate.cpp)
target_link_libraries(vda5050_rate PRIVATE agv::server_vda5050 agv_warnings)
add_executable(vda5050_tool vda5050/vda5050_tool.cpp)
target_link_libraries(vda5050_tool PRIVATE agv::server_vda5050 agv_warnings)
add_test(NAME vda5050.interop
  COMMAND ${AGV_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/vda5050/vda5050_interop.test.mjs
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(vda5050.interop PROPERTIES LABELS vda5050 TIMEOUT 60
  ENVIRONMENT "AGV_VDA5050_TOOL=$<TARGET_FILE:vda5050_tool>")
# The station as master control: three vda-5050-lib vehicles driven by `serve --mqtt` in the
# paper's triangle over orders (about 17 s).
add_test(NAME vda5050.formation
  COMMAND ${AGV_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/vda5050/vda5050_formation.test.mjs
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(vda5050.formation PROPERTIES LABELS vda5050 TIMEOUT 90
  ENVIRONMENT "AGV_BINARY=$<TARGET_FILE:agv-station>")
# One vehicle's broker connection lost mid-run: stale, lost, the others paused, the alarm
# acknowledged, the run resumed and completed (about 25 s).
add_test(NAME vda5050.link_loss
  COMMAND ${AGV_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/vda5050/vda5050_link_loss.test.mjs
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(vda5050.link_loss PROPERTIES LABELS vda5050 TIMEOUT 120
  ENVIRONMENT "AGV_BINARY=$<TARGET_FILE:agv-station>")

# A stored run exported as MCAP, read back by npm @mcap/core and validated against Foxglove's
# schemas (npm @foxglove/schemas); label interop.
add_test(NAME interop.mcap_export
  COMMAND ${AGV_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/foxglove/mcap_export.test.mjs
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(interop.mcap_export PROPERTIES LABELS interop TIMEOUT 120
  ENVIRONMENT "AGV_BINARY=$<TARGET_FILE:agv-station>")

# The live Foxglove endpoint, spoken to by npm @foxglove/ws-protocol's FoxgloveClient; label
# interop.
add_test(NAME interop.foxglove_live
  COMMAND ${AGV_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/foxglove/live.test.mjs
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(interop.foxglove_live PROPERTIES LABELS interop TIMEOUT 150
  ENVIRONMENT "AGV_BINARY=$<TARGET_FILE:agv-station>")

# End to end over loopback UDP: `agv-station serve` + `agv-station vehicle` emulators as
# separate processes, driven by node --test (tests/e2e). One CTest test per case so they run in
# parallel; label e2e (Release only: they run in real time, ~1 min each).
foreach(_case mavlink json mixed)
  add_test(NAME e2e.control.${_case}
    COMMAND ${AGV_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/e2e/control.test.mjs
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(e2e.control.${_case} PROPERTIES LABELS e2e TIMEOUT 180
    ENVIRONMENT "AGV_BINARY=$<TARGET_FILE:agv-station>;E2E_CASE=${_case}")
endforeach()
foreach(_case relay relay_mavlink watchdog alarms)
  add_test(NAME e2e.${_case}
    COMMAND ${AGV_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/e2e/safety.test.mjs
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(e2e.${_case} PROPERTIES LABELS e2e TIMEOUT 90
    ENVIRONMENT "AGV_BINARY=$<TARGET_FILE:agv-station>;E2E_CASE=${_case}")
endforeach()
