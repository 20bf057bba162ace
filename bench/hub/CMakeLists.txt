# Micro benchmarks of the per-skeleton hot path (Google Benchmark).
add_executable(bench_hot_path hot_path_bench.cpp)
target_link_libraries(bench_hot_path PRIVATE mh_net mh_hub mh_tracker_synthetic benchmark::benchmark)
mh_target_defaults(bench_hot_path)

# Hub-added latency and CPU of the real motionhub process under load (a driver program),
# against a bare relay in the same run; load shapes, variants (fusion, recorder, a
# WebSocket client of the control server, Boost.Beast) and idle trackers: see the source.
find_package(Boost 1.74 REQUIRED)
add_executable(bench_hub_latency hub_latency_bench.cpp)
target_link_libraries(bench_hub_latency PRIVATE mh_net mh_tracker_synthetic nlohmann_json::nlohmann_json Boost::headers)
target_include_directories(bench_hub_latency PRIVATE "${PROJECT_SOURCE_DIR}/tests")
target_compile_definitions(bench_hub_latency PRIVATE MH_BINARY="$<TARGET_FILE:motionhub>")
mh_target_defaults(bench_hub_latency)
