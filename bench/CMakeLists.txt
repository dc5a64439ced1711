# Google Benchmark executables, one per bench/*.cpp (bench_<name>). Not run by ctest.
file(GLOB _bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${_bench_srcs})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE skylane::sim skylane::traffic skylane::planner
    skylane::octomap fcl skylane::geographiclib benchmark::benchmark skylane_flags)
  target_compile_definitions(${name} PRIVATE SKYLANE_SHARED_DATA="${SKYLANE_SHARED_DATA}"
    SKYLANE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
