cmake_minimum_required(VERSION 3.25)
project(agv_station VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(AGV_WERROR "Treat warnings as errors" OFF)
option(AGV_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
option(AGV_BUILD_TESTS "Build the unit tests" ON)
option(AGV_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(AGV_FUZZ "Build the libFuzzer targets (clang only)" OFF)
# The targets that drive the whole REST API need every part of the server instrumented (about 90
# sources): CI's short runs leave them out (its budget), the deep runs (tests/load/fuzz_deep.sh)
# build them.
option(AGV_FUZZ_WHOLE_STATION "Also build the fuzz targets of the whole REST API" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# Warnings for our own targets only; third-party headers come in as system headers.
add_library(agv_warnings INTERFACE)
target_compile_options(agv_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  -Wno-sign-conversion -Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  # GCC 12 reports -Wrestrict false positives inside libstdc++ for `"literal" + std::string`
  # (GCC bug 105329); the warning is fixed in GCC 13.
  target_compile_options(agv_warnings INTERFACE -Wno-restrict)
endif()
if(AGV_WERROR)
  target_compile_options(agv_warnings INTERFACE -Werror)
endif()
if(AGV_SANITIZE)
  target_compile_options(agv_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # The sanitizers' instrumentation makes GCC report -Wmaybe-uninitialized inside libstdc++
    # (std::regex, std::function); the same code is warning-free in the plain -Werror build.
    target_compile_options(agv_warnings INTERFACE -Wno-maybe-uninitialized)
  endif()
  target_link_options(agv_warnings INTERFACE -fsanitize=address,undefined)
endif()
if(AGV_FUZZ AND CMAKE_CXX_COMPILER_ID MATCHES Clang)
  # Every library of ours is instrumented for libFuzzer's coverage and the sanitizers, so that the
  # targets that drive whole parts (the scenario loader, the REST router) see into them.
  target_compile_options(agv_warnings INTERFACE -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(octomap REQUIRED)
find_package(CLI11 2 REQUIRED)
find_package(Threads REQUIRED)
find_package(SQLiteCpp REQUIRED)

# OctoMap's config exports plain variables; wrap them in an imported target so that its headers
# are system headers and -Werror stays usable.
if(NOT TARGET agv_octomap)
  add_library(agv_octomap INTERFACE)
  target_include_directories(agv_octomap SYSTEM INTERFACE ${OCTOMAP_INCLUDE_DIRS})
  target_link_libraries(agv_octomap INTERFACE ${OCTOMAP_LIBRARIES})
endif()

add_subdirectory(control)
add_subdirectory(sim)
add_subdirectory(server)

if(AGV_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# libFuzzer targets (clang only): cmake -DAGV_FUZZ=ON -DAGV_BUILD_TESTS=OFF with CXX=clang++.
# The codec is built straight from its source so the fuzzer needs none of the other libraries'
# link dependencies instrumented.
if(CMAKE_CXX_COMPILER_ID MATCHES Clang AND AGV_FUZZ)
  add_executable(mavlink_fuzz fuzz/mavlink_fuzz.cpp server/link/mavlink/mavlink.cpp
    server/link/mavlink/mavlink_messages.cpp server/link/mavlink/mavlink_signing.cpp)
  target_include_directories(mavlink_fuzz PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(mavlink_fuzz PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined
    -fno-sanitize-recover=undefined)
  target_link_options(mavlink_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(mavlink_fuzz PRIVATE agv_warnings)
  # The JSON-over-UDP parser; corpus in fuzz/corpus/json_udp (the examples of docs/udp-protocol.md).
  add_executable(json_udp_fuzz fuzz/json_udp_fuzz.cpp server/link/json/json_udp.cpp
    server/core/json_depth.cpp)
  target_include_directories(json_udp_fuzz PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(json_udp_fuzz PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined
    -fno-sanitize-recover=undefined)
  target_link_options(json_udp_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(json_udp_fuzz PRIVATE agv_warnings nlohmann_json::nlohmann_json)
  # What a Foxglove WebSocket client sends; corpus in fuzz/corpus/foxglove_client.
  add_executable(foxglove_client_fuzz fuzz/foxglove_client_fuzz.cpp
    server/foxglove/live_client.cpp server/core/json_depth.cpp)
  target_include_directories(foxglove_client_fuzz PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(foxglove_client_fuzz PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined
    -fno-sanitize-recover=undefined)
  target_link_options(foxglove_client_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(foxglove_client_fuzz PRIVATE agv_warnings nlohmann_json::nlohmann_json)
  # The VDA 5050 message parsers, every topic; corpus in fuzz/corpus/vda5050 (schema-valid
  # messages of each topic).
  add_executable(vda5050_fuzz fuzz/vda5050_fuzz.cpp server/vda5050/json_reader.cpp
    server/vda5050/message_read.cpp server/vda5050/message_write.cpp server/core/json_parse.cpp
    server/core/json_depth.cpp)
  target_include_directories(vda5050_fuzz PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(vda5050_fuzz PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined
    -fno-sanitize-recover=undefined)
  target_link_options(vda5050_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(vda5050_fuzz PRIVATE agv_warnings nlohmann_json::nlohmann_json)
  # Targets on whole parts of the station, linked against its (instrumented) libraries; each has
  # its corpus in fuzz/corpus/<name without _fuzz>/ (docs/benchmarks.md, "Fuzzing").
  set(_part_targets scenario site_map ws_client multipart)
  if(AGV_FUZZ_WHOLE_STATION)
    list(APPEND _part_targets api_router telemetry_query)
  endif()
  foreach(_target ${_part_targets})
    add_executable(${_target}_fuzz fuzz/${_target}_fuzz.cpp)
    target_include_directories(${_target}_fuzz PRIVATE ${PROJECT_SOURCE_DIR})
    target_compile_options(${_target}_fuzz PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined
      -fno-sanitize-recover=undefined)
    target_link_options(${_target}_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(${_target}_fuzz PRIVATE agv_warnings)
  endforeach()
  target_sources(ws_client_fuzz PRIVATE server/http/ws_protocol.cpp)
  target_link_libraries(ws_client_fuzz PRIVATE agv::server_core)
  target_link_libraries(multipart_fuzz PRIVATE agv::server_core)
  target_link_libraries(scenario_fuzz PRIVATE agv::server_scenario)
  target_link_libraries(site_map_fuzz PRIVATE agv::sim)
  if(AGV_FUZZ_WHOLE_STATION)
    foreach(_target api_router telemetry_query)
      target_link_libraries(${_target}_fuzz PRIVATE agv::server_api)
      target_compile_definitions(${_target}_fuzz PRIVATE
        AGV_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/sim/scenarios")
    endforeach()
  endif()
endif()
