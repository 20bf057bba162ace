mh_add_test(fusion_test
  SOURCES association_test.cpp calibration_test.cpp fusion_test.cpp one_euro_test.cpp simulate_test.cpp
          integration_test.cpp hub_session_test.cpp fusion_processor_test.cpp accuracy_profile_test.cpp
  LIBS mh_fusion mh_processor_fusion mh_tracker_synthetic mh_hub mh_plugins)

# Accuracy regression on a slice of a real take, with the accuracy benchmark's core
# (bench/fusion/accuracy.cpp, compiled here too so it runs without MH_BUILD_BENCH).
mh_add_test(accuracy_test
  SOURCES accuracy_test.cpp ${PROJECT_SOURCE_DIR}/bench/fusion/accuracy.cpp
  LIBS mh_fusion mh_processor_fusion mh_tracker_bvh mh_tracker_synthetic mh_plugins)
target_include_directories(accuracy_test PRIVATE "${PROJECT_SOURCE_DIR}/bench/fusion")
