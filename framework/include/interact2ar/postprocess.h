// Postprocess steps: plugins that clean up a finished motion (foot skating, floor penetration).
//
// A step takes a whole clip, [T, P, 315] in the representation (representation.h, world frame,
// metres), its frame rate and optionally foot contacts, and returns the cleaned clip with a
// report (before / after figures, solver summary). Steps run in the order listed in a
// "postprocess" JSON array, the same array for `generate`, `export`, `refine` and the jobs:
//
//   "postprocess": [{"type": "postprocess.foot_contact_ceres", "max_iterations": 50}]
#pragma once

#include <string>
#include <vector>

#include <ATen/core/Tensor.h>
#include <nlohmann/json.hpp>

#include "interact2ar/component.h"
#include "interact2ar/export.h"

namespace interact2ar {

class PluginRegistry;

struct INTERACT2AR_API PostprocessResult {
  at::Tensor motion;     // [T, P, 315] float32, same shape as the input
  nlohmann::json report; // a JSON object; what it holds is the step's to document
};

class INTERACT2AR_API Postprocess : public Component {
 public:
  static constexpr PluginKind kind = PluginKind::kPostprocess;
  ~Postprocess() override;

  // motion: [T, P, 315] float; contacts: [T, P, 4] bool (motion/quality.h's foot joints) or
  // undefined, in which case the step detects them itself if it needs them.
  virtual PostprocessResult apply(const at::Tensor& motion, double fps, const at::Tensor& contacts) = 0;
};

// A built chain of steps. An empty chain returns its input.
class INTERACT2AR_API PostprocessChain {
 public:
  PostprocessChain();
  ~PostprocessChain();
  PostprocessChain(PostprocessChain&&) noexcept;
  PostprocessChain& operator=(PostprocessChain&&) noexcept;

  // spec: a JSON array of plugin configurations (or null: no steps); pointer: where the array
  // sits in its file, for error messages ("/postprocess"). ConfigError on anything else.
  static PostprocessChain build(const PluginRegistry& registry, const nlohmann::json& spec, const std::string& pointer);

  bool empty() const { return steps_.empty(); }
  // The resolved configurations of the steps, as a JSON array.
  nlohmann::json config() const;
  // Runs every step; report is an array with one {"type", ...report} object per step.
  PostprocessResult apply(const at::Tensor& motion, double fps, const at::Tensor& contacts = at::Tensor()) const;

 private:
  std::vector<std::unique_ptr<Postprocess>> steps_;
};

// Reads a --postprocess command-line value: a JSON file, or inline JSON text, holding an array of
// steps or an object with a "postprocess" array. UsageError when it is neither.
INTERACT2AR_API nlohmann::json read_postprocess_argument(const std::string& value);

}  // namespace interact2ar
