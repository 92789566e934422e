// The sampling options of `generate` and `stream` (sampling.h: the same settings and defaults as
// the JSON sections of `evaluate` and the quickstart).
#pragma once

#include <string>

#include <boost/program_options.hpp>

#include "interact2ar/errors.h"
#include "interact2ar/sampling.h"

namespace interact2ar::cli {

// --steps, --guidance, --eta, --memory, --window, --seam-blend, --seam-anchor and --seam-inpaint into `s` (and --memory's raw
// text into `memory_arg`: a plugin id, JSON text or a JSON file, see memory_argument()).
inline void add_sampler_options(boost::program_options::options_description& options, SamplerSettings& s, std::string& memory_arg) {
  namespace po = boost::program_options;
  options.add_options()
      ("steps", po::value<int64_t>(&s.steps),
       ("DDIM steps (default " + std::to_string(SamplerSettings::kWholeSequenceSteps) + "; " + std::to_string(SamplerSettings::kWindowSteps) +
        " per window when autoregressive)").c_str())
      ("guidance", po::value<double>(&s.guidance)->default_value(s.guidance), "classifier-free guidance scale (1: none)")
      ("eta", po::value<double>(&s.eta)->default_value(s.eta), "DDIM stochasticity, 0..1 (0: deterministic; 1: DDPM-like, fresh noise every step)")
      ("memory", po::value<std::string>(&memory_arg), "autoregressive: memory plugin id or JSON (default: the checkpoint's, when trained in windows)")
      ("window", po::value<int64_t>(&s.window),
       ("autoregressive: frames per window (default: the checkpoint's window_frames, else " + std::to_string(SamplerSettings::kWindowFrames) + ")").c_str())
      ("seam-blend", po::value<int64_t>(&s.seam_blend_frames)->default_value(s.seam_blend_frames),
       "autoregressive: frames over which each window's jump from the history fades out (0: raw windows)")
      ("seam-anchor", po::bool_switch(&s.seam_anchor),
       "autoregressive: at every DDIM step, shift each window's root translation so that it starts where the history was going")
      ("seam-inpaint", po::value<int64_t>(&s.seam_inpaint_frames)->default_value(s.seam_inpaint_frames),
       "autoregressive: frames each window starts early, fixed on every DDIM step to the last frames made (0: off)");
}

// The bounds SamplerSettings::read checks in JSON, as usage errors of `command`.
inline void check_sampler_options(const std::string& command, const boost::program_options::variables_map& vm, const SamplerSettings& s) {
  if (vm.count("steps") && (s.steps < 1 || s.steps > SamplerSettings::kMaxSteps)) {
    throw UsageError(command + ": --steps must be 1.." + std::to_string(SamplerSettings::kMaxSteps) + ", got " + std::to_string(s.steps));
  }
  if (s.guidance < 0) throw UsageError(command + ": --guidance must be >= 0, got " + std::to_string(s.guidance));
  if (s.eta < 0 || s.eta > 1) throw UsageError(command + ": --eta must be in 0..1, got " + std::to_string(s.eta));
  if (vm.count("window") && s.window < 1) throw UsageError(command + ": --window must be >= 1, got " + std::to_string(s.window));
  if (s.seam_blend_frames < 0) throw UsageError(command + ": --seam-blend must be >= 0, got " + std::to_string(s.seam_blend_frames));
  if (s.seam_inpaint_frames < 0) throw UsageError(command + ": --seam-inpaint must be >= 0, got " + std::to_string(s.seam_inpaint_frames));
}

// Whether --steps, --guidance or --eta was given.
inline bool ddim_options_given(const boost::program_options::variables_map& vm) {
  return vm.count("steps") > 0 || !vm["guidance"].defaulted() || !vm["eta"].defaulted();
}

// A learned baseline decodes with its own settings (model.baseline in its checkpoint's
// configuration): the DDIM options would be silently ignored, so they are refused.
inline void refuse_ddim_options_for_baseline(const std::string& command, const std::string& checkpoint, bool is_baseline, bool ddim_given) {
  if (is_baseline && ddim_given) {
    throw UsageError(command + ": " + checkpoint +
                     " is a learned baseline, which decodes with its own settings (model.baseline in its configuration), not --steps, --guidance or --eta");
  }
}

}  // namespace interact2ar::cli
