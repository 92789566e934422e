// interact2ar: the one executable (cli.cc: the command line).
#include "commands.h"

int main(int argc, char** argv) { return interact2ar::cli::run(argc, argv); }
