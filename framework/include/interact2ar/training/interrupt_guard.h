// Ctrl-C during a training: the loop finishes its step, writes a checkpoint and stops, so the run
// continues with --resume instead of losing everything since the last checkpoint.
//
// The guard installs a SIGINT handler that only sets a flag (the loop polls requested() between
// steps) and puts the previous handler back when it goes out of scope: on a normal return, on a
// diverged loss, on a shard's exception alike. One guard at a time per process.
#pragma once

#include "interact2ar/export.h"

namespace interact2ar::training {

class INTERACT2AR_API InterruptGuard {
 public:
  InterruptGuard();   // clears the flag, installs the handler
  ~InterruptGuard();  // restores the handler that was installed before
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;

  // Whether SIGINT arrived since the guard was made.
  bool requested() const;

 private:
  void (*previous_)(int);
};

}  // namespace interact2ar::training
