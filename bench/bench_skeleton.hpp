// Benchmark input: one walking person from the synthetic scene (a realistic, fully
// populated 21-joint skeleton), the same for every benchmark that needs one.
#pragma once

#include "core/skeleton.hpp"
#include "trackers/synthetic/synthetic_scene.hpp"

namespace mh::bench {

inline core::Skeleton walking_person() {
  trackers::synthetic::SceneConfig cfg;
  cfg.people = 1;
  cfg.motion = trackers::synthetic::Motion::Walk;
  trackers::synthetic::Scene scene(cfg);
  core::Skeleton s;
  scene.sample(1.234, 0, s);
  return s;
}

}  // namespace mh::bench
