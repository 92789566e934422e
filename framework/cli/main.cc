// interact2ar: the one executable (cli.cc: the command line).
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <cstring>
#include <string>

#include "commands.h"

namespace {

// The subcommand: the first argument that is neither a global option nor the value of one.
std::string command_of(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--threads" || a == "--log-level" || a == "--plugin-dir") {
      ++i;
      continue;
    }
    if (a.rfind("-", 0) != 0) return a;
  }
  return "";
}

// OpenMP threads that spin while they wait for work (libgomp's default) starve every other
// process on the cores: a stream beside a training ran 15 times slower. Generation, which is what
// runs beside other work and waits on short kernels, therefore runs with OMP_WAIT_POLICY=PASSIVE
// unless the user set a policy. libgomp reads it when it loads, before main: the process starts
// itself again with it set (if that fails, it carries on as it is).
void wait_passively_when_generating(int argc, char** argv) {
  const std::string command = command_of(argc, argv);
  if ((command != "stream" && command != "generate") || std::getenv("OMP_WAIT_POLICY") != nullptr) return;
  ::setenv("OMP_WAIT_POLICY", "PASSIVE", 1);
  ::execv("/proc/self/exe", argv);
}

}  // namespace

int main(int argc, char** argv) {
  wait_passively_when_generating(argc, argv);
  // Past a file-size limit a write fails with EFBIG, which the writers report as a clear error
  // (keeping the previous file), instead of the signal killing the process mid-write.
  std::signal(SIGXFSZ, SIG_IGN);
  return interact2ar::cli::run(argc, argv);
}
