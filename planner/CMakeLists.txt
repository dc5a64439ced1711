# skylane::planner: geodesy, airspace and its OctoMap, planning grids, the A* family.
file(GLOB SKYLANE_PLANNER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(skylane_planner STATIC ${SKYLANE_PLANNER_SOURCES})
add_library(skylane::planner ALIAS skylane_planner)
target_include_directories(skylane_planner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(skylane_planner
  PUBLIC Eigen3::Eigen skylane_flags
  PRIVATE skylane::octomap fcl skylane::geographiclib)
