// A motion clip on disk: the toolkit's own output format, and Inter-X sequences read as clips.
//
// Toolkit motion file (".npz"): motion float32 [T, P, 315] (representation.h), fps float64 (),
// text unicode (K,) the prompt(s), world_offset float32 (3,) the vector subtracted from every
// translation during preprocessing (zeros when the clip was generated in the normalised frame).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>

#include "interact2ar/export.h"

namespace interact2ar::motion {

struct INTERACT2AR_API MotionClip {
  at::Tensor motion;         // [T, P, 315] float32
  double fps = 30.0;
  std::vector<std::string> texts;
  at::Tensor world_offset;   // [3] float32
  std::string source;        // where it was read from, for messages
};

// Reads a toolkit motion file, or an Inter-X sequence given as its folder
// <root>/motions/<id> (preprocessed as the dataset reader does, no length limits).
INTERACT2AR_API MotionClip read_motion(const std::filesystem::path& path);
INTERACT2AR_API void write_motion(const std::filesystem::path& path, const MotionClip& clip);

// Resamples [T, P, 315] from one frame rate to another: translations linearly, rotations by
// normalised quaternion interpolation along the shorter arc. Same clip when the rates are equal.
INTERACT2AR_API at::Tensor resample(const at::Tensor& motion, double from_fps, double to_fps);

}  // namespace interact2ar::motion
