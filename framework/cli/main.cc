// interact2ar: the one executable (cli.cc: the command line).
#include <csignal>

#include "commands.h"

int main(int argc, char** argv) {
  // Past a file-size limit a write fails with EFBIG, which the writers report as a clear error
  // (keeping the previous file), instead of the signal killing the process mid-write.
  std::signal(SIGXFSZ, SIG_IGN);
  return interact2ar::cli::run(argc, argv);
}
