#include "interact2ar/render/viewer.h"

#include <ATen/ATen.h>

#include <nlohmann/json.hpp>

#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/logging.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/motion_file.h"
#include "interact2ar/motion/skeleton.h"
#include "interact2ar/motion/statistics.h"
#include "interact2ar/npm_packages.h"
#include "interact2ar/render/palette.h"

namespace interact2ar::render {

namespace fs = std::filesystem;

namespace {

// Sizes of the figure (m): trunk and limbs, the head, fingers; face joints are not drawn.
constexpr double kBodyJointRadius = 0.035, kHeadRadius = 0.09, kHandJointRadius = 0.009;
constexpr double kBodyBoneRadius = 0.028, kHandBoneRadius = 0.007;

// What the page inlines from the three.js package.
constexpr const char* kThreeModule = "build/three.module.min.js";
constexpr const char* kOrbitControls = "examples/jsm/controls/OrbitControls.js";

std::string base64(const void* data, size_t size) {
  static const char* alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const auto* b = static_cast<const unsigned char*>(data);
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  for (size_t i = 0; i < size; i += 3) {
    const uint32_t n = (uint32_t{b[i]} << 16) | (i + 1 < size ? uint32_t{b[i + 1]} << 8 : 0) | (i + 2 < size ? b[i + 2] : 0);
    out += alphabet[(n >> 18) & 63];
    out += alphabet[(n >> 12) & 63];
    out += i + 1 < size ? alphabet[(n >> 6) & 63] : '=';
    out += i + 2 < size ? alphabet[n & 63] : '=';
  }
  return out;
}

std::string base64_floats(const at::Tensor& t) {
  const at::Tensor c = t.to(at::kFloat).contiguous();
  return base64(c.data_ptr<float>(), static_cast<size_t>(c.numel()) * sizeof(float));
}

// Per joint: the sphere's radius and the radius of the bone from its parent (0: not drawn).
void figure_radii(nlohmann::json& doc) {
  const motion::Skeleton& sk = motion::smplx_skeleton();
  std::vector<double> joint(motion::kJoints, kBodyJointRadius), bone(motion::kJoints, kBodyBoneRadius);
  for (const char* hand : {"left_hand", "right_hand"}) {
    for (int64_t j : sk.groups.at(hand)) {
      joint[static_cast<size_t>(j)] = kHandJointRadius;
      bone[static_cast<size_t>(j)] = kHandBoneRadius;
    }
  }
  for (int64_t j : sk.groups.at("face")) joint[static_cast<size_t>(j)] = bone[static_cast<size_t>(j)] = 0.0;
  joint[static_cast<size_t>(sk.index("head"))] = kHeadRadius;
  doc["parents"] = sk.parents;
  doc["joint_radius_m"] = joint;
  doc["bone_radius_m"] = bone;
}

nlohmann::json panel_json(const ViewerPanel& panel, double fps) {
  if (!panel.motion.defined() || panel.motion.dim() != 3 || panel.motion.size(0) < 1) {
    throw DataError("viewer: panel '" + panel.title + "' has no motion [T, P, 315]");
  }
  const at::Tensor x = motion::resample(panel.motion.to(at::kFloat), panel.fps, fps);
  const int64_t T = x.size(0), P = x.size(1);
  const double scale = fps / panel.fps;  // segment and seam frames at the page's rate
  const at::Tensor positions = motion::forward_kinematics(x.to(at::kDouble)).positions;  // [T, P, 55, 3]
  nlohmann::json segments = nlohmann::json::array();
  for (const ViewerSegment& s : panel.segments) {
    segments.push_back({{"text", s.text}, {"start", std::llround(static_cast<double>(s.start) * scale)},
                        {"frames", std::llround(static_cast<double>(s.frames) * scale)}});
  }
  if (segments.empty()) {
    std::string text;
    for (const std::string& t : panel.texts) text += (text.empty() ? "" : " | ") + t;
    segments.push_back({{"text", text}, {"start", 0}, {"frames", T}});
  }
  std::vector<int64_t> seams;
  for (int64_t s : panel.seams) seams.push_back(std::llround(static_cast<double>(s) * scale));
  nlohmann::json out = {{"title", panel.title}, {"frames", T}, {"persons", P}, {"positions", base64_floats(positions)},
                        {"segments", segments}, {"seams", seams}, {"closest_m", nullptr}};
  if (P >= 2) out["closest_m"] = base64_floats(motion::closest_distance_per_frame(positions));
  return out;
}

// JSON inside <script>: "</" must not appear, or the browser would end the element there.
std::string script_safe(std::string json) {
  for (size_t at = json.find("</"); at != std::string::npos; at = json.find("</", at + 2)) json.replace(at, 2, "<\\/");
  return json;
}

std::string html_escaped(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

// Fills the template's fields in the order they appear, each searched after the previous value,
// so that a value (a prompt, say) that happens to contain a field's name is left as it is.
std::string filled(std::string page, const std::vector<std::pair<std::string, std::string>>& fields) {
  size_t from = 0;
  for (const auto& [field, value] : fields) {
    const size_t at = page.find(field, from);
    if (at == std::string::npos) throw DataError("viewer: the page template has no " + field + " (in order)");
    page.replace(at, field.size(), value);
    from = at + value.size();
  }
  return page;
}

fs::path three_dir() {
  std::string why;
  const std::optional<fs::path> dir = npm_package_dir("three", &why);
  if (!dir) throw DataError("viewer: " + why);
  return *dir;
}

}  // namespace

ViewerPanel viewer_panel(const motion::MotionClip& clip, const std::string& title) {
  ViewerPanel p;
  p.title = title;
  p.motion = clip.motion;
  p.fps = clip.fps;
  p.texts = clip.texts;
  return p;
}

bool viewer_available(std::string* why) {
  std::string reason;
  const std::optional<fs::path> dir = npm_package_dir("three", &reason);
  if (dir && !fs::is_regular_file(*dir / kThreeModule)) reason = "three.js package " + dir->string() + " has no " + kThreeModule;
  if (why != nullptr) *why = reason;
  return reason.empty();
}

std::string viewer_html(const std::vector<ViewerPanel>& panels, const std::string& title) {
  if (panels.empty()) throw DataError("viewer: no motion to show");
  if (panels.size() > kMaxViewerPanels) {
    throw DataError("viewer: " + std::to_string(panels.size()) + " motions, at most " + std::to_string(kMaxViewerPanels) + " side by side");
  }
  const fs::path three = three_dir();
  const double fps = panels[0].fps;
  nlohmann::json doc = {{"title", title}, {"fps", fps}, {"panels", nlohmann::json::array()}};
  figure_radii(doc);
  nlohmann::json colors = nlohmann::json::array();
  for (int64_t p = 0; p < kPersonColors; ++p) colors.push_back(person_color(p));
  doc["colors"] = colors;
  for (const ViewerPanel& panel : panels) doc["panels"].push_back(panel_json(panel, fps));

  auto module_url = [](const fs::path& file) {
    const std::string code = read_text_file(file);
    return "data:text/javascript;base64," + base64(code.data(), code.size());
  };
  const nlohmann::json importmap = {{"imports", {{"three", module_url(three / kThreeModule)},
                                                 {"three/addons/controls/OrbitControls.js", module_url(three / kOrbitControls)}}}};
  return filled(read_text_file(motion::data_dir() / "viewer.html"),
                {{"@TITLE@", html_escaped(title)},
                 {"@IMPORTMAP@", script_safe(importmap.dump())},
                 {"@DATA@", script_safe(doc.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace))},
                 {"@VIEWER_JS@", read_text_file(motion::data_dir() / "viewer.js")}});
}

void write_viewer(const fs::path& file, const std::vector<ViewerPanel>& panels, const std::string& title) {
  write_file_atomic(file, viewer_html(panels, title));
}

void keep_first_panels(std::vector<ViewerPanel>& panels, const std::string& where) {
  if (panels.size() <= kMaxViewerPanels) return;
  log_warn("viewer: showing the first ", kMaxViewerPanels, " of ", panels.size(), " motions (", where, ")");
  panels.resize(kMaxViewerPanels);
}

bool write_viewer_if_available(const fs::path& file, std::vector<ViewerPanel> panels, const std::string& title) {
  std::string why;
  if (!viewer_available(&why)) {
    log_warn("viewer not written (", file.string(), "): ", why);
    return false;
  }
  keep_first_panels(panels, file.string());
  write_viewer(file, panels, title);
  return true;
}

}  // namespace interact2ar::render
