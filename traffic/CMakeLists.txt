# skylane::traffic: flight intents, fleets, echelons, conflict detection, avoidance decisions.
file(GLOB SKYLANE_TRAFFIC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(skylane_traffic STATIC ${SKYLANE_TRAFFIC_SOURCES})
add_library(skylane::traffic ALIAS skylane_traffic)
target_include_directories(skylane_traffic PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(skylane_traffic PUBLIC skylane::planner Eigen3::Eigen skylane_flags)
# The detectors' box-overlap scans and batch loops are plain loops over arrays: let GCC vectorise
# them at -O2 too (IEEE semantics are kept: no fast-math, no reassociation).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/conflict_detector.cpp PROPERTIES
  COMPILE_OPTIONS "-ftree-vectorize;-fvect-cost-model=dynamic")
