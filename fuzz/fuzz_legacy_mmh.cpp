// libFuzzer: the original MotionHub's XML recordings (.mmh), read by record::parse_legacy_mmh
// (the same parser read_legacy_mmh, `motionhub inspect/export/play` and the take tracker use
// after reading the file). A bad file must be a TakeError naming the line; a good one must
// give a consistent stream (skeleton indices in range, times finite and not decreasing).
#include <cmath>
#include <cstdint>
#include <string_view>

#include "record/take_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view xml(reinterpret_cast<const char*>(data), size);
  mh::record::LegacyTake take;
  try {
    take = mh::record::parse_legacy_mmh(xml, "fuzz.mmh");
  } catch (const mh::record::TakeError&) {
    return 0;
  }
  const auto& st = take.stream;
  double prev = 0;
  for (const auto& f : st.frames) {
    if (std::size_t{f.first_skeleton} + f.skeleton_count > st.skeletons.size()) __builtin_trap();
    if (!std::isfinite(f.time_s) || f.time_s < prev) __builtin_trap();
    prev = f.time_s;
  }
  for (const auto& s : st.skeletons)
    for (const auto& j : s.joints)
      if (!j.position.allFinite() || !j.rotation.coeffs().allFinite()) __builtin_trap();
  (void)take.info.recovery_note();
  (void)st.frame_interval_s();
  return 0;
}
