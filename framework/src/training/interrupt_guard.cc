#include "interact2ar/training/interrupt_guard.h"

#include <atomic>
#include <csignal>

namespace interact2ar::training {

namespace {
std::atomic<bool> g_interrupted{false};
extern "C" void on_interrupt(int) { g_interrupted = true; }
}  // namespace

InterruptGuard::InterruptGuard() {
  g_interrupted = false;
  previous_ = std::signal(SIGINT, on_interrupt);
}

InterruptGuard::~InterruptGuard() { std::signal(SIGINT, previous_ == SIG_ERR ? SIG_DFL : previous_); }

bool InterruptGuard::requested() const { return g_interrupted.load(); }

}  // namespace interact2ar::training
