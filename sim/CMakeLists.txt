# agv::sim: world, sensors, shared occupancy grid and deterministic stepping. No I/O.
file(GLOB AGV_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(agv_sim STATIC ${AGV_SIM_SOURCES})
add_library(agv::sim ALIAS agv_sim)
target_include_directories(agv_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(agv_sim PUBLIC agv::control agv_octomap PRIVATE agv_warnings)
