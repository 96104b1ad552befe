cmake_minimum_required(VERSION 3.25)
# Line tables only in the default build: backtraces, sanitizer reports and
# profiles keep file:line, and the compiler spends a quarter less time
# (docs/BENCHMARKS.md, "Build"). BUILD_TYPE=Debug keeps full debug info.
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -g1 -DNDEBUG" CACHE STRING "Flags of the RelWithDebInfo build")
project(terrain_atlas VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(TA_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# Unity batches (several files compiled as one) for the targets that gain most;
# OFF builds every file on its own, which proves each one includes what it uses.
option(TA_UNITY_BUILD "Compile the tests, atlas, storage and api in unity batches" ON)
# What the build includes. OFF skips a part and whatever only it needs:
# tests/ (and Catch2), bench/, and the web viewer's bundle (web/, and node):
# atlasd then has no default --web-root and serves the API without a viewer
# (the web viewer's end-to-end test is left out with it).
option(TA_BUILD_TESTS "Build the tests (tests/) and register them with ctest" ON)
option(TA_BUILD_WEB "Bundle the web viewer (web/viewer.cmake, needs node and web/node_modules)" ON)
option(TA_BUILD_BENCH "Build the benchmarks (bench/), which `make bench` runs" ON)
option(TA_WERROR "Make warnings errors (-Werror on the ta_warnings interface target)" ON)
# libFuzzer targets (fuzz/) in a build tree of their own (`make fuzz`): clang
# only; the libraries get -fsanitize=fuzzer-no-link,address,undefined (through
# ta_sanitize) and only what the fuzzers link is built: no tests, benches,
# viewer or tools, and of the server its framing library alone.
option(TA_FUZZ "Build the libFuzzer targets (fuzz/) and only what they need; clang only" OFF)
if(TA_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TA_FUZZ needs clang (libFuzzer); `make fuzz` configures clang++-16")
  endif()
  set(TA_BUILD_TESTS OFF CACHE BOOL "" FORCE)
  set(TA_BUILD_BENCH OFF CACHE BOOL "" FORCE)
  set(TA_BUILD_WEB OFF CACHE BOOL "" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# Every third-party package is found once, here.
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CGAL 5.5 REQUIRED)
find_package(draco REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS system)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto SSL)
find_package(zstd REQUIRED)
find_package(ZLIB REQUIRED)
# LZ4 frames (ROS 2 bags' MCAP chunks): Debian's liblz4-dev ships pkg-config only.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
# libpq (Debian's libpq-dev ships pkg-config): the PostgreSQL backend, linked
# into storage only.
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
if(TA_BUILD_TESTS)
  find_package(Catch2 2.13 REQUIRED)
endif()
find_package(GDAL 3.6 REQUIRED)
find_package(PROJ 9 REQUIRED CONFIG)
# `atlas push`'s HTTP(S) client (Debian's libcurl4-openssl-dev).
find_package(CURL 7.88 REQUIRED)

# Warnings live on an interface target so they apply to our code only.
add_library(ta_warnings INTERFACE)
# clang has no -Wshadow=local (the gcc build checks shadowing for both).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(ta_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow=local)
else()
  target_compile_options(ta_warnings INTERFACE -Wall -Wextra -Wpedantic)
endif()
if(TA_WERROR)
  target_compile_options(ta_warnings INTERFACE -Werror)
endif()

add_library(ta_sanitize INTERFACE)
if(TA_FUZZ)
  # Coverage for libFuzzer in every library; the fuzzer's own main() is
  # linked only into the targets (fuzz/CMakeLists.txt).
  target_compile_options(ta_sanitize INTERFACE -fsanitize=fuzzer-no-link,address,undefined
                                               -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(ta_sanitize INTERFACE -fsanitize=address,undefined)
elseif(TA_SANITIZE)
  target_compile_options(ta_sanitize INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                                               -fno-sanitize-recover=undefined)
  target_link_options(ta_sanitize INTERFACE -fsanitize=address,undefined)
endif()

add_subdirectory(meshing)
add_subdirectory(geo)
add_subdirectory(storage)
add_subdirectory(bag)
add_subdirectory(api)
if(TA_FUZZ)
  add_subdirectory(server)  # its framing library alone (server/CMakeLists.txt)
  add_subdirectory(fuzz)
else()
  add_subdirectory(tools/sim)
  add_subdirectory(cli)
  add_subdirectory(server)
  add_subdirectory(tools)
endif()
if(TA_BUILD_WEB)
  include(web/viewer.cmake)
endif()

# enable_testing rather than include(CTest): a dependency's config resets
# BUILD_TESTING; TA_BUILD_TESTS says whether the tests are built.
if(TA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TA_BUILD_BENCH)
  add_subdirectory(bench)
endif()
