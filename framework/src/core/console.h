// Private to the framework: the shared stderr lock and the on-screen progress line, so log lines
// and a live progress bar never garble each other.
#pragma once

#include <mutex>
#include <string>

namespace interact2ar::detail {

std::mutex& console_mutex();
// The progress line currently drawn on the terminal ("" when none). Guarded by console_mutex().
std::string& active_progress_line();
bool stderr_is_terminal();

}  // namespace interact2ar::detail
