# Every third-party package, found once at the top level. A missing one stops the configure
# step and names the Debian 12 package that provides it (`make deps` installs them all).
macro(skylane_require name debian)
  find_package(${name} ${ARGN} QUIET)
  if(NOT ${name}_FOUND)
    message(FATAL_ERROR "skylane: required package '${name}' not found. "
                        "Install the Debian package(s): apt-get install ${debian}")
  endif()
  message(STATUS "skylane: found ${name}")
endmacro()

skylane_require(Eigen3 libeigen3-dev 3.3 NO_MODULE)
skylane_require(Bullet libbullet-dev)
skylane_require(CycloneDDS cyclonedds-dev)
skylane_require(octomap liboctomap-dev)
skylane_require(fcl libfcl-dev)
skylane_require(spdlog libspdlog-dev)
skylane_require(GTest "libgtest-dev libgmock-dev")
skylane_require(GeographicLib libgeographiclib-dev)
skylane_require(yaml-cpp libyaml-cpp-dev)
skylane_require(nlohmann_json nlohmann-json3-dev)
skylane_require(CLI11 libcli11-dev)
skylane_require(benchmark libbenchmark-dev)
find_program(IDLC_EXECUTABLE idlc)
if(NOT IDLC_EXECUTABLE)
  message(FATAL_ERROR "skylane: Cyclone DDS IDL compiler 'idlc' not found. "
                      "Install the Debian packages: apt-get install cyclonedds-tools cyclonedds-dev")
endif()

# Bullet's Debian config gives paths relative to its root.
if(NOT TARGET skylane::bullet)
  add_library(skylane::bullet INTERFACE IMPORTED)
  set_target_properties(skylane::bullet PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${BULLET_ROOT_DIR}/${BULLET_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES "BulletDynamics;BulletCollision;LinearMath")
endif()
if(NOT TARGET skylane::octomap)
  add_library(skylane::octomap INTERFACE IMPORTED)
  set_target_properties(skylane::octomap PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${OCTOMAP_INCLUDE_DIRS}"
    INTERFACE_LINK_LIBRARIES "${OCTOMAP_LIBRARIES}")
endif()
if(NOT TARGET skylane::geographiclib)
  add_library(skylane::geographiclib INTERFACE IMPORTED)
  set_target_properties(skylane::geographiclib PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${GeographicLib_INCLUDE_DIRS}"
    INTERFACE_LINK_LIBRARIES "${GeographicLib_LIBRARIES}")
endif()
