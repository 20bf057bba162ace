// The original MotionHub's XML recordings (.mmh), read with a small pull parser for their fixed
// structure: <Frames><Frame_N><Skeleton_N><Joint_NAME><position><x/><y/><z/></position>
// <rotation><x/><y/><z/><w/></rotation><confidence/></Joint_NAME>...</Skeleton_N>
// <frametime/></Frame_N>...</Frames>. frametime is the frame's duration in seconds (the
// original writes each frame's duration when the next one arrives; the last is 0).
//
// Safety: no DTDs or entity expansion (a DOCTYPE is rejected), depth and size limits, every
// number checked (finite), every error names the line. Positions are taken as hub space (the
// original's skeleton space is right-handed, Y up, metres, like the hub's). Rotations are not:
// the original's are relative to a reference T-pose facing -Z (its sender streams these same
// numbers, and its Unity plug-in reads them so; see net/mmh_protocol.hpp,
// MotionHubUnityPlugin), ours to one facing +Z, so hub = file * Ry(180 deg).
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/sanitize.hpp"
#include "record/take_reader.hpp"

namespace mh::record {

namespace {

constexpr std::size_t kMaxDepth = 16;
constexpr std::size_t kMaxLegacyBytes = std::size_t{1} << 31;

class Pull {
 public:
  enum class Ev { Start, End, Text, Eof };
  Pull(std::string_view s, const std::string& source) : s_(s), source_(source) {
    if (s_.starts_with("\xEF\xBB\xBF")) s_.remove_prefix(3), pos_ = 0;
  }

  [[noreturn]] void fail(const std::string& msg) const {
    throw TakeError(source_ + ":" + std::to_string(line_) + ": " + msg);
  }
  int line() const { return line_; }

  // Next event; `name` for Start/End, `text` (trimmed) for Text.
  Ev next(std::string_view& name, std::string_view& text) {
    while (true) {
      if (self_closing_) {
        self_closing_ = false;
        name = pending_name_;
        return Ev::End;
      }
      if (pos_ >= s_.size()) return Ev::Eof;
      if (s_[pos_] != '<') {
        const std::size_t lt = s_.find('<', pos_);
        const std::size_t end = lt == std::string_view::npos ? s_.size() : lt;
        text = trim(advance_to(end));
        if (text.empty()) continue;
        if (text.find('&') != std::string_view::npos) fail("entity references are not supported in .mmh values");
        return Ev::Text;
      }
      if (s_.substr(pos_, 4) == "<!--") {
        const std::size_t e = s_.find("-->", pos_ + 4);
        if (e == std::string_view::npos) fail("unterminated comment");
        advance_to(e + 3);
        continue;
      }
      if (s_.substr(pos_, 2) == "<?") {
        const std::size_t e = s_.find("?>", pos_ + 2);
        if (e == std::string_view::npos) fail("unterminated processing instruction");
        advance_to(e + 2);
        continue;
      }
      if (s_.substr(pos_, 2) == "<!") fail("DOCTYPE/CDATA sections are not part of the .mmh format");
      const bool closing = s_.substr(pos_, 2) == "</";
      std::size_t p = pos_ + (closing ? 2 : 1);
      const std::size_t name_start = p;
      while (p < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[p])) || s_[p] == '_' || s_[p] == '-' ||
                               s_[p] == '.' || s_[p] == ':'))
        ++p;
      if (p == name_start) fail("malformed tag");
      name = s_.substr(name_start, p - name_start);
      // Attributes are allowed and ignored (the format has none); quoted values may hold '>'.
      char quote = 0;
      while (p < s_.size()) {
        const char c = s_[p];
        if (quote) {
          if (c == quote) quote = 0;
        } else if (c == '"' || c == '\'') {
          quote = c;
        } else if (c == '>') {
          break;
        }
        ++p;
      }
      if (p >= s_.size()) fail("unterminated tag <" + std::string(name) + ">");
      const bool self = !closing && s_[p - 1] == '/';
      advance_to(p + 1);
      if (closing) return Ev::End;
      if (self) {
        self_closing_ = true;
        pending_name_ = name;
      }
      return Ev::Start;
    }
  }

 private:
  static std::string_view trim(std::string_view t) {
    while (!t.empty() && std::isspace(static_cast<unsigned char>(t.front()))) t.remove_prefix(1);
    while (!t.empty() && std::isspace(static_cast<unsigned char>(t.back()))) t.remove_suffix(1);
    return t;
  }
  std::string_view advance_to(std::size_t end) {
    const std::string_view part = s_.substr(pos_, end - pos_);
    for (char c : part)
      if (c == '\n') ++line_;
    pos_ = end;
    return part;
  }

  std::string_view s_;
  const std::string& source_;
  std::size_t pos_ = 0;
  int line_ = 1;
  bool self_closing_ = false;
  std::string_view pending_name_;
};

double number(Pull& p, std::string_view text, std::string_view what) {
  double v = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || ptr != text.data() + text.size() || !std::isfinite(v))
    p.fail(std::string(what) + ": expected a number, found '" + std::string(text.substr(0, 40)) + "'");
  return v;
}

bool index_suffix(std::string_view name, std::string_view prefix, std::uint64_t& out) {
  if (!name.starts_with(prefix)) return false;
  const auto digits = name.substr(prefix.size());
  const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), out);
  return !digits.empty() && ec == std::errc() && ptr == digits.data() + digits.size();
}

}  // namespace

LegacyTake parse_legacy_mmh(std::string_view xml, const std::string& source, core::TrackerId tracker_id) {
  LegacyTake out;
  out.info.path = source;
  out.info.format = "mmh";
  out.info.name = source;
  out.info.clean_close = true;
  out.info.hub_version = "MotionHub (original, XML)";
  out.stream.kind = FrameKind::Raw;
  out.stream.tracker_id = tracker_id;

  Pull p(xml, source);
  std::vector<std::string_view> stack;
  std::string_view name, text;
  double t = 0;
  double frametime = 0;
  bool any_frametime = false;
  core::Skeleton* skel = nullptr;
  int joint = -1;
  std::string_view group;  // "position" / "rotation"
  double pos[3] = {}, rot[4] = {0, 0, 0, 1};
  bool seen_root = false;

  while (true) {
    const auto ev = p.next(name, text);
    if (ev == Pull::Ev::Eof) break;
    if (ev == Pull::Ev::Start) {
      if (stack.size() >= kMaxDepth) p.fail("elements nested too deeply");
      const std::size_t depth = stack.size();
      if (depth == 0) {
        if (seen_root) p.fail("more than one root element");
        if (name != "Frames") p.fail("root element is <" + std::string(name) + ">, expected <Frames>");
        seen_root = true;
      } else if (depth == 1) {
        std::uint64_t n = 0;
        if (!index_suffix(name, "Frame_", n)) p.fail("expected <Frame_N> in <Frames>, found <" + std::string(name) + ">");
        StreamFrame f;
        f.time_s = t;
        f.sequence = n;
        f.first_skeleton = static_cast<std::uint32_t>(out.stream.skeletons.size());
        out.stream.frames.push_back(f);
        frametime = 0;
      } else if (depth == 2) {
        std::uint64_t n = 0;
        if (name == "frametime") {
        } else if (index_suffix(name, "Skeleton_", n)) {
          auto& f = out.stream.frames.back();
          if (f.skeleton_count >= core::kMaxSkeletonsPerFrame) p.fail("more than 16 skeletons in one frame");
          out.stream.skeletons.emplace_back();
          skel = &out.stream.skeletons.back();
          skel->source_id = n;
          ++f.skeleton_count;
        } else {
          p.fail("expected <Skeleton_N> or <frametime>, found <" + std::string(name) + ">");
        }
      } else if (depth == 3) {
        if (stack[2] == "frametime") p.fail("<frametime> holds a number, not <" + std::string(name) + ">");
        if (!name.starts_with("Joint_")) p.fail("expected <Joint_NAME>, found <" + std::string(name) + ">");
        const auto j = core::joint_from_name(name.substr(6));
        if (!j) p.fail("unknown joint '" + std::string(name.substr(6)) + "'");
        joint = static_cast<int>(core::index(*j));
        pos[0] = pos[1] = pos[2] = 0;
        rot[0] = rot[1] = rot[2] = 0;
        rot[3] = 1;
        skel->joints[static_cast<std::size_t>(joint)].confidence = core::Confidence::None;
      } else if (depth == 4) {
        if (name != "position" && name != "rotation" && name != "confidence")
          p.fail("expected <position>, <rotation> or <confidence>, found <" + std::string(name) + ">");
        group = name;
      } else if (depth == 5) {
        if (group == "confidence") p.fail("<confidence> holds a number");
        const bool ok = name.size() == 1 && (name[0] == 'x' || name[0] == 'y' || name[0] == 'z' ||
                                             (name[0] == 'w' && group == "rotation"));
        if (!ok) p.fail("unexpected <" + std::string(name) + "> in <" + std::string(group) + ">");
      } else {
        p.fail("unexpected <" + std::string(name) + ">");
      }
      stack.push_back(name);
    } else if (ev == Pull::Ev::End) {
      if (stack.empty() || stack.back() != name)
        p.fail("</" + std::string(name) + "> does not close <" + (stack.empty() ? std::string() : std::string(stack.back())) + ">");
      const std::size_t depth = stack.size() - 1;
      if (depth == 1) t += frametime;
      if (depth == 3 && joint >= 0) {
        auto& jp = skel->joints[static_cast<std::size_t>(joint)];
        jp.position = Eigen::Vector3f(static_cast<float>(pos[0]), static_cast<float>(pos[1]), static_cast<float>(pos[2]));
        Eigen::Quaternionf q(static_cast<float>(rot[3]), static_cast<float>(rot[0]), static_cast<float>(rot[1]),
                             static_cast<float>(rot[2]));
        const Eigen::Quaternionf half_turn_y(0.0f, 0.0f, 1.0f, 0.0f);  // (w, x, y, z)
        jp.rotation = q.norm() > 1e-6f ? Eigen::Quaternionf(q.normalized() * half_turn_y) : Eigen::Quaternionf::Identity();
        joint = -1;
      }
      stack.pop_back();
    } else {  // text
      const std::size_t depth = stack.size();
      if (depth == 3 && stack[2] == "frametime") {
        frametime = number(p, text, "frametime");
        if (frametime < 0 || frametime > 3600) p.fail("frametime out of range (0..3600 s)");
        if (frametime > 0) any_frametime = true;
      } else if (depth == 5 && stack[4] == "confidence") {
        const double c = number(p, text, "confidence");
        if (c < 0 || c > 3 || c != std::floor(c)) p.fail("confidence must be 0-3");
        skel->joints[static_cast<std::size_t>(joint)].confidence = static_cast<core::Confidence>(static_cast<int>(c));
      } else if (depth == 6) {
        const std::string what = std::string(stack[4]) + "." + std::string(stack[5]);
        const double v = number(p, text, what);
        // Finite as a double is not enough: 1e300 becomes an infinite float, and rotation
        // components beyond ~1e18 overflow the float norm (a NaN rotation).
        if (stack[4] == "position" && !(std::abs(v) <= core::kMaxAbsPositionM))
          p.fail(what + ": out of range (at most 10 km)");
        if (stack[4] == "rotation" && !(std::abs(v) <= 1e6)) p.fail(what + ": out of range (a quaternion component)");
        const char axis = stack[5][0];
        const int i = axis == 'x' ? 0 : axis == 'y' ? 1 : axis == 'z' ? 2 : 3;
        if (stack[4] == "position") pos[i] = v;
        else rot[i] = v;
      } else {
        p.fail("unexpected text '" + std::string(text.substr(0, 40)) + "'");
      }
    }
  }
  if (!seen_root) p.fail("no <Frames> element (empty file?)");
  if (!stack.empty()) p.fail("file ends inside <" + std::string(stack.back()) + "> (truncated?)");
  if (!any_frametime && out.stream.frames.size() > 1) {
    // No durations at all: assume the original's usual 30 Hz.
    for (std::size_t i = 0; i < out.stream.frames.size(); ++i) out.stream.frames[i].time_s = static_cast<double>(i) / 30.0;
  }
  out.info.frames = out.stream.frames.size();
  if (!out.stream.frames.empty()) {
    out.info.duration_s = out.stream.frames.back().time_s - out.stream.frames.front().time_s;
    out.info.last_frame_s = out.stream.frames.back().time_s;
    out.info.streams.push_back({FrameKind::Raw, tracker_id, out.info.frames, out.stream.frames.front().time_s,
                                out.stream.frames.back().time_s});
  }
  out.info.trackers.push_back({tracker_id, "mmh", "tracker", "MotionHub recording", nlohmann::json::object(),
                               nlohmann::json::object()});
  return out;
}

LegacyTake read_legacy_mmh(const std::string& path, core::TrackerId tracker_id) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw TakeError(path + ": cannot open");
  in.seekg(0, std::ios::end);
  const auto size = static_cast<std::size_t>(in.tellg());
  if (size > kMaxLegacyBytes) throw TakeError(path + ": larger than 2 GiB");
  in.seekg(0);
  std::string text(size, '\0');
  in.read(text.data(), static_cast<std::streamsize>(size));
  auto t = parse_legacy_mmh(text, path, tracker_id);
  t.info.path = path;
  return t;
}

}  // namespace mh::record
