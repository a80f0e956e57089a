cmake_minimum_required(VERSION 3.25)
project(hatchd VERSION 0.1.0 DESCRIPTION "LiDAR hatch localisation daemon" LANGUAGES C CXX)

# Default the build type only when the caller has not chosen one.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# ccache where it is installed (tools/install-deps.sh installs it): the normal and sanitizer
# builds of one CI run, and runs after it, recompile only what changed. HATCH_CCACHE=OFF, or a
# launcher set by the caller, leaves it out.
option(HATCH_CCACHE "Compile through ccache when it is installed" ON)
find_program(HATCH_CCACHE_PROGRAM ccache)
if(HATCH_CCACHE AND HATCH_CCACHE_PROGRAM AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
    set(CMAKE_C_COMPILER_LAUNCHER ${HATCH_CCACHE_PROGRAM})
    set(CMAKE_CXX_COMPILER_LAUNCHER ${HATCH_CCACHE_PROGRAM})
endif()

option(HATCH_BUILD_TESTS "Build the unit and integration tests" ${PROJECT_IS_TOP_LEVEL})
option(HATCH_BUILD_BENCHMARKS "Build the Google Benchmark executables" ${PROJECT_IS_TOP_LEVEL})

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(HatchDefaults)

# ---------------------------------------------------------------- dependencies
# Debian 12 packages only (tools/install-deps.sh installs them); nothing is fetched.
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED)  # Asio, header-only
find_package(spdlog REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(PNG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus>=3.1.6)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

# ---------------------------------------------------------------- the rooms
# Dependencies point one way: core <- drivers <- daemon <- tools (README.md "Layout").
add_subdirectory(src/core)
# Beside the core and independent of it: the YAML rules the daemon and hatch-sim share.
add_subdirectory(src/yaml)
add_subdirectory(drivers/m8)
add_subdirectory(drivers/pt)
add_subdirectory(drivers/capture)
add_subdirectory(src/daemon)
add_subdirectory(src/daemon/web)
# The PT simulator first: hatch-sim's live mode serves it.
add_subdirectory(tools/pt-sim)
add_subdirectory(tools/hatch-sim)
add_subdirectory(tools/hatch-eval)
add_subdirectory(tools/hatchctl)

# ---------------------------------------------------------------- tests
if(HATCH_BUILD_TESTS OR HATCH_BUILD_BENCHMARKS)
    find_package(GTest REQUIRED)
    find_package(benchmark REQUIRED)
    include(GoogleTest)
    enable_testing()
    add_subdirectory(tests)
endif()
include(HatchInstall)
