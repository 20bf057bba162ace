# Fusion benchmarks: calibration solve time, fusion per fused frame, filter per joint.
add_executable(bench_fusion fusion_bench.cpp)
target_link_libraries(bench_fusion PRIVATE mh_fusion mh_tracker_synthetic mh_plugins benchmark::benchmark)
target_include_directories(bench_fusion PRIVATE "${PROJECT_SOURCE_DIR}/tests")
mh_target_defaults(bench_fusion)

# Accuracy on the shipped BVH takes (docs/ACCURACY.md). accuracy.cpp is also compiled into
# tests/fusion's accuracy regression test.
add_executable(bench_accuracy accuracy_bench.cpp accuracy.cpp)
target_link_libraries(bench_accuracy PRIVATE mh_fusion mh_processor_fusion mh_tracker_bvh mh_tracker_synthetic mh_plugins)
target_include_directories(bench_accuracy PRIVATE "${PROJECT_SOURCE_DIR}/tests")
target_compile_definitions(bench_accuracy PRIVATE MH_DATA_DIR="${MH_DATA_DIR}")
mh_target_defaults(bench_accuracy)
