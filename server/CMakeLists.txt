# agv::server: everything at the edge (scenario files, CSV, CLI); the executable is thin.
file(GLOB AGV_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER AGV_SERVER_SOURCES EXCLUDE REGEX ".*/main\\.cpp$")
add_library(agv_server STATIC ${AGV_SERVER_SOURCES})
add_library(agv::server ALIAS agv_server)
target_include_directories(agv_server PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(agv_server PUBLIC AGV_VERSION="${PROJECT_VERSION}"
  AGV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(agv_server PUBLIC agv::sim nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE agv_warnings)
# The run store: SQLite through SQLiteCpp (public: tests inspect the file directly), and the
# migrations/*.sql files compiled in.
target_link_libraries(agv_server PUBLIC SQLiteCpp)
include(${CMAKE_CURRENT_SOURCE_DIR}/migrations_embed.cmake)
agv_embed_migrations(agv_server ${PROJECT_SOURCE_DIR}/migrations)

# The REST API's OpenAPI document, compiled in (GET /api/v1/openapi.json).
set(_openapi_cpp ${CMAKE_CURRENT_BINARY_DIR}/generated/openapi_embedded.cpp)
add_custom_command(
  OUTPUT ${_openapi_cpp}
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/openapi.json -DOUT=${_openapi_cpp}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_openapi.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/openapi.json ${CMAKE_CURRENT_SOURCE_DIR}/embed_openapi.cmake
  COMMENT "Embedding server/openapi.json"
  VERBATIM)
target_sources(agv_server PRIVATE ${_openapi_cpp})
# HTTP + WebSocket (Beast/Asio, header-only) live in http_server.cpp alone; spdlog for logs.
find_package(Boost 1.81 REQUIRED)
find_package(spdlog REQUIRED)
target_link_libraries(agv_server PUBLIC Boost::headers spdlog::spdlog)

add_executable(agv-station main.cpp)
target_link_libraries(agv-station PRIVATE agv::server CLI11::CLI11 agv_warnings)
set_target_properties(agv-station PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
