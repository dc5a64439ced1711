# skylane::sim: world state, dynamics (Bullet), controller, step loop, commands, reports, the
# DDS bridge (only here) and the `skylane` CLI.
file(GLOB SKYLANE_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(skylane_sim STATIC ${SKYLANE_SIM_SOURCES})
add_library(skylane::sim ALIAS skylane_sim)
target_include_directories(skylane_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(skylane_sim
  PUBLIC skylane::traffic skylane::planner skylane_flags
  PRIVATE skylane::bullet skylane::idl CycloneDDS::ddsc spdlog::spdlog yaml-cpp nlohmann_json::nlohmann_json)
target_compile_definitions(skylane_sim PRIVATE SKYLANE_VERSION="${PROJECT_VERSION}")

file(GLOB SKYLANE_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(skylane ${SKYLANE_CLI_SOURCES})
set_target_properties(skylane PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
target_link_libraries(skylane PRIVATE skylane::sim skylane::traffic skylane::planner
  CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json skylane_flags)
target_compile_definitions(skylane PRIVATE SKYLANE_VERSION="${PROJECT_VERSION}")
