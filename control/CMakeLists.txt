# agv::control: the paper's equations. Pure: no I/O, no JSON, no sockets.
file(GLOB AGV_CONTROL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(agv_control STATIC ${AGV_CONTROL_SOURCES})
add_library(agv::control ALIAS agv_control)
target_include_directories(agv_control PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(agv_control PUBLIC Eigen3::Eigen PRIVATE agv_warnings)
