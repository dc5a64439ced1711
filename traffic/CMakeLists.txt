# skylane::traffic: flight intents, fleets, echelons, conflict detection, avoidance decisions.
file(GLOB SKYLANE_TRAFFIC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(skylane_traffic STATIC ${SKYLANE_TRAFFIC_SOURCES})
add_library(skylane::traffic ALIAS skylane_traffic)
target_include_directories(skylane_traffic PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(skylane_traffic PUBLIC skylane::planner Eigen3::Eigen skylane_flags)
