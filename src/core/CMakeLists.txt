# mh_core: the skeleton model, math, concurrency and plug-in interfaces. Depends on
# nothing else of MotionHub; everything else depends on it.
add_library(mh_core STATIC
  body_model.cpp
  event_loop.cpp
  bone_agreement.cpp
  math.cpp
  params.cpp
  playback_clock.cpp
  posture.cpp
  sanitize.cpp
  stats.cpp
  tracker.cpp
  waker.cpp
)
target_include_directories(mh_core PUBLIC "${PROJECT_SOURCE_DIR}/src")
target_link_libraries(mh_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json spdlog::spdlog Threads::Threads)
mh_target_defaults(mh_core)
