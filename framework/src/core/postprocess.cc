#include "interact2ar/postprocess.h"

#include <ATen/ATen.h>

#include <filesystem>

#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/plugin_registry.h"

namespace interact2ar {

Postprocess::~Postprocess() = default;

PostprocessChain::PostprocessChain() = default;
PostprocessChain::~PostprocessChain() = default;
PostprocessChain::PostprocessChain(PostprocessChain&&) noexcept = default;
PostprocessChain& PostprocessChain::operator=(PostprocessChain&&) noexcept = default;

PostprocessChain PostprocessChain::build(const PluginRegistry& registry, const nlohmann::json& spec, const std::string& pointer) {
  PostprocessChain chain;
  if (spec.is_null()) return chain;
  if (!spec.is_array()) {
    ConfigError e("must be an array of postprocess steps, e.g. [{\"type\": \"postprocess.foot_contact_ceres\"}], got " + spec.dump());
    e.set_pointer(pointer);
    throw e;
  }
  for (size_t i = 0; i < spec.size(); ++i) {
    chain.steps_.push_back(registry.create_as<Postprocess>(spec[i], pointer + "/" + std::to_string(i)));
  }
  return chain;
}

nlohmann::json PostprocessChain::config() const {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& s : steps_) out.push_back(s->config());
  return out;
}

PostprocessResult PostprocessChain::apply(const at::Tensor& motion, double fps, const at::Tensor& contacts) const {
  PostprocessResult result{motion, nlohmann::json::array()};
  for (const auto& s : steps_) {
    PostprocessResult step = s->apply(result.motion, fps, contacts);
    if (!step.motion.defined() || !step.motion.sizes().equals(motion.sizes())) {
      throw PluginError("postprocess step " + s->config().value("type", std::string("?")) + " returned a motion of another shape");
    }
    nlohmann::json report = {{"type", s->config().value("type", std::string("?"))}};
    if (step.report.is_object()) report.update(step.report);
    result.report.push_back(std::move(report));
    result.motion = step.motion.to(at::kFloat).contiguous();
  }
  return result;
}

nlohmann::json read_postprocess_argument(const std::string& value) {
  nlohmann::json j;
  std::error_code ec;
  const bool looks_inline = !value.empty() && (value.front() == '[' || value.front() == '{');
  if (!looks_inline && std::filesystem::is_regular_file(value, ec)) {
    j = read_json_file(value);
  } else {
    j = nlohmann::json::parse(value, nullptr, false);
    if (j.is_discarded()) {
      throw UsageError("--postprocess: \"" + value + "\" is neither a JSON file nor JSON text (e.g. '[{\"type\": \"postprocess.foot_contact_ceres\"}]')");
    }
  }
  if (j.is_object() && j.contains("postprocess")) j = j.at("postprocess");
  if (j.is_object() && j.contains("type")) j = nlohmann::json::array({j});
  if (!j.is_array()) throw UsageError("--postprocess: expected an array of steps or an object with a \"postprocess\" array, got " + j.dump());
  return j;
}

}  // namespace interact2ar
