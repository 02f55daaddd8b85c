# agv::sim: world, sensors, shared occupancy grid, site map readers and deterministic stepping.
# The site map readers (site_map*.cpp) are the only file I/O here.
find_package(yaml-cpp REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(AGV_STB_PC REQUIRED stb)

# stb_image (Debian's libstb: the implementation is compiled into libstb, so no source defines
# STB_IMAGE_IMPLEMENTATION). Its header warns under -Wconversion: a system include.
if(NOT TARGET agv_stb)
  add_library(agv_stb INTERFACE)
  target_include_directories(agv_stb SYSTEM INTERFACE ${AGV_STB_PC_INCLUDE_DIRS})
  target_link_libraries(agv_stb INTERFACE ${AGV_STB_PC_LINK_LIBRARIES})
endif()

file(GLOB AGV_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(agv_sim STATIC ${AGV_SIM_SOURCES})
add_library(agv::sim ALIAS agv_sim)
target_include_directories(agv_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(agv_sim PUBLIC agv::control agv_octomap PRIVATE agv_warnings yaml-cpp agv_stb)
