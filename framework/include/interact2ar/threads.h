// The one place that decides how many threads the process uses.
//
// libtorch (intra-op pool, and through it OpenMP/OpenBLAS) and TBB each have their own pool;
// left alone, torch here starts with one thread and TBB with all cores. configure_threads() is
// called once at start-up by the CLI. Code that runs torch inside TBB tasks must use
// ScopedTorchThreads(1) in the task, or the two pools oversubscribe the cores.
#pragma once

#include "interact2ar/export.h"

namespace interact2ar {

// `threads` <= 0 means all hardware threads. Returns the number configured.
INTERACT2AR_API int configure_threads(int threads);
// The number set by configure_threads(), or the hardware count before it was called.
INTERACT2AR_API int configured_threads();

// Sets torch's intra-op thread count for the current thread's scope and restores it after.
class INTERACT2AR_API ScopedTorchThreads {
 public:
  explicit ScopedTorchThreads(int threads);
  ~ScopedTorchThreads();
  ScopedTorchThreads(const ScopedTorchThreads&) = delete;
  ScopedTorchThreads& operator=(const ScopedTorchThreads&) = delete;

 private:
  int previous_;
};

}  // namespace interact2ar
