# libFuzzer targets, one per network decoder and file reader, plus the config loader and the
# control API. A project of its own because it must be
# built with clang (-fsanitize=fuzzer,address,undefined) while the product builds with
# g++; it compiles just the pure decoder sources it fuzzes. Run: scripts/fuzz.sh [SECONDS].
cmake_minimum_required(VERSION 3.20)
project(MotionHubFuzz LANGUAGES CXX)
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "fuzz/: configure with -DCMAKE_CXX_COMPILER=clang++ (libFuzzer)")
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_path(OSCPACK_INCLUDE_DIR osc/OscOutboundPacketStream.h PATH_SUFFIXES oscpack REQUIRED)
find_library(OSCPACK_LIBRARY oscpack REQUIRED)
set(SRC "${CMAKE_CURRENT_SOURCE_DIR}/../src")

function(mh_add_fuzzer name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE "${SRC}" "${OSCPACK_INCLUDE_DIR}")
  target_link_libraries(${name} PRIVATE Eigen3::Eigen "${OSCPACK_LIBRARY}")
  target_compile_options(${name} PRIVATE -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endfunction()

# Every decoder fuzzer carries the shared value checks (core/sanitize) and traps when a
# decoder accepts something they refuse.
set(SANITIZE "${SRC}/core/sanitize.cpp")
mh_add_fuzzer(fuzz_mmh fuzz_mmh.cpp "${SRC}/net/mmh_protocol.cpp" "${SANITIZE}")
mh_add_fuzzer(fuzz_natnet fuzz_natnet.cpp "${SRC}/trackers/natnet/natnet_protocol.cpp" "${SANITIZE}")
mh_add_fuzzer(fuzz_xsens fuzz_xsens.cpp "${SRC}/trackers/xsens/xsens_protocol.cpp" "${SRC}/core/math.cpp" "${SANITIZE}")
mh_add_fuzzer(fuzz_vmc fuzz_vmc.cpp "${SRC}/trackers/vmc/vmc_protocol.cpp" "${SRC}/core/body_model.cpp" "${SRC}/core/math.cpp"
              "${SANITIZE}")
# File readers: a user points a tracker at any file.
mh_add_fuzzer(fuzz_bvh fuzz_bvh.cpp "${SRC}/trackers/bvh/bvh_parser.cpp" "${SRC}/trackers/bvh/bvh_mapping.cpp"
              "${SRC}/trackers/bvh/bvh_pose.cpp" "${SRC}/core/params.cpp" "${SRC}/core/math.cpp"
              "${SRC}/core/bone_agreement.cpp")
mh_add_fuzzer(fuzz_k4abt_json fuzz_k4abt_json.cpp "${SRC}/trackers/azure_kinect_json/k4abt_json.cpp"
              "${SRC}/trackers/azure_kinect/k4abt_convert.cpp" "${SRC}/core/math.cpp" "${SANITIZE}")

# Readers and handlers that need the project's libraries (the config loader, the control API,
# takes): the MotionHub tree is built here too, with clang, coverage instrumentation and the
# same sanitizers, only the libraries these targets link (EXCLUDE_FROM_ALL; no tests, benches).
add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
add_link_options(-fsanitize=address,undefined)
set(MH_BUILD_TESTS OFF CACHE BOOL "" FORCE)
set(MH_BUILD_BENCH OFF CACHE BOOL "" FORCE)
add_subdirectory("${CMAKE_CURRENT_SOURCE_DIR}/.." motionhub EXCLUDE_FROM_ALL)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(spdlog REQUIRED)
find_package(SQLite3 REQUIRED)

# A user's motionhub.toml: parse + validate with the built-in registry (app/config.cpp).
mh_add_fuzzer(fuzz_config fuzz_config.cpp "${SRC}/app/config.cpp")
target_compile_definitions(fuzz_config PRIVATE MH_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../data" MH_VERSION="fuzz")
target_link_libraries(fuzz_config PRIVATE mh_hub mh_plugins tomlplusplus::tomlplusplus)
# HTTP requests to the control API, without sockets (server/api.cpp and its pure helpers).
mh_add_fuzzer(fuzz_api fuzz_api.cpp "${SRC}/server/api.cpp" "${SRC}/server/http_util.cpp" "${SRC}/server/live_feed.cpp")
target_link_libraries(fuzz_api PRIVATE mh_hub mh_plugins nlohmann_json::nlohmann_json spdlog::spdlog dl)
# Take files (SQLite) and original MotionHub .mmh recordings (record/).
mh_add_fuzzer(fuzz_take fuzz_take.cpp)
target_link_libraries(fuzz_take PRIVATE mh_record SQLite::SQLite3)
mh_add_fuzzer(fuzz_legacy_mmh fuzz_legacy_mmh.cpp)
target_link_libraries(fuzz_legacy_mmh PRIVATE mh_record)
