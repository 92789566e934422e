// `interact2ar launch --nproc-per-node N [--nnodes K --node-rank R --master HOST:PORT] -- <command> ...`
//
// Starts N copies of `interact2ar <command> ...` on the local host with the torchrun environment
// (RANK, WORLD_SIZE, LOCAL_RANK, LOCAL_WORLD_SIZE, MASTER_ADDR, MASTER_PORT) for node R of K, so
// that they form one c10d group (training/distributed.h) with the other nodes' workers. The
// global options (--plugin-dir, --log-level, --threads) go to every worker; without --threads
// each worker gets the cores divided by N (at least one), so that N workers do not oversubscribe
// the machine. SIGINT, SIGTERM and SIGHUP are passed on to the workers. When a worker fails, the others are sent
// SIGTERM (and SIGKILL after kStopGraceSeconds), and launch exits with the failed worker's code
// (128 + signal when it was killed); 0 when all succeed.
#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <iostream>
#include <thread>

#include "cli_util.h"
#include "interact2ar/logging.h"
#include "interact2ar/threads.h"
#include "interact2ar/training/distributed.h"

extern char** environ;

namespace interact2ar::cli {

namespace {

constexpr int kStopGraceSeconds = 30;
constexpr int kMaxWorkersPerNode = 1024;

struct LaunchArgs {
  int64_t nproc = 0, nnodes = 1, node_rank = 0;
  std::string master_addr = "127.0.0.1";
  int64_t master_port = training::kDefaultMasterPort;
  std::vector<std::string> command;
};

int64_t integer_option(const std::string& name, const std::string& value, int64_t lo, int64_t hi) {
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(value.c_str(), &end, 10);
  if (value.empty() || errno != 0 || *end != '\0' || v < lo || v > hi) {
    throw UsageError("launch: " + name + " must be an integer in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got '" + value + "'");
  }
  return v;
}

const char* kUsage = "launch --nproc-per-node N [--nnodes K --node-rank R --master HOST:PORT] -- <command> [arguments]";

// launch's own options come first; the first argument that is not one of them (or "--") starts
// the workers' command line, which is passed on untouched.
bool parse_launch_args(const Args& args, LaunchArgs& a) {
  size_t i = 0;
  auto value = [&](const std::string& name, const std::string& arg) -> std::string {
    if (arg.size() > name.size() && arg[name.size()] == '=') return arg.substr(name.size() + 1);
    if (i + 1 >= args.size()) throw UsageError("launch: " + name + " needs a value (usage: interact2ar " + kUsage + ")");
    return args[++i];
  };
  for (; i < args.size(); ++i) {
    const std::string& arg = args[i];
    auto is = [&](const std::string& name) { return arg == name || arg.rfind(name + "=", 0) == 0; };
    if (arg == "--help" || arg == "-h") {
      std::cout << "usage: interact2ar " << kUsage << "\n\n"
                << "  --nproc-per-node N  workers on this machine\n"
                << "  --nnodes K          machines (default 1)\n"
                << "  --node-rank R       this machine's index, 0..K-1 (default 0)\n"
                << "  --master HOST:PORT  where rank 0 (node 0) hosts the rendezvous (default 127.0.0.1:"
                << training::kDefaultMasterPort << ")\n";
      return false;
    }
    if (is("--nproc-per-node")) {
      a.nproc = integer_option("--nproc-per-node", value("--nproc-per-node", arg), 1, kMaxWorkersPerNode);
    } else if (is("--nnodes")) {
      a.nnodes = integer_option("--nnodes", value("--nnodes", arg), 1, 1 << 16);
    } else if (is("--node-rank")) {
      a.node_rank = integer_option("--node-rank", value("--node-rank", arg), 0, (1 << 16) - 1);
    } else if (is("--master")) {
      const std::string m = value("--master", arg);
      const size_t colon = m.rfind(':');
      if (colon == std::string::npos || colon == 0) throw UsageError("launch: --master must be HOST:PORT, got '" + m + "'");
      a.master_addr = m.substr(0, colon);
      a.master_port = integer_option("--master's port", m.substr(colon + 1), 1, 65535);
    } else {
      if (arg == "--") ++i;
      break;
    }
  }
  a.command.assign(args.begin() + static_cast<std::ptrdiff_t>(std::min(i, args.size())), args.end());
  if (a.nproc == 0) throw UsageError("launch: --nproc-per-node is required (usage: interact2ar " + std::string(kUsage) + ")");
  if (a.node_rank >= a.nnodes) throw UsageError("launch: --node-rank " + std::to_string(a.node_rank) + " is not below --nnodes " + std::to_string(a.nnodes));
  if (a.command.empty()) throw UsageError("launch: which command? e.g. interact2ar launch --nproc-per-node 2 -- train experiment.json");
  if (a.command[0] == "launch") throw UsageError("launch: the workers' command cannot be launch itself");
  return true;
}

// The workers' pids, for the signal handler (which may only touch async-signal-safe state).
std::vector<pid_t> g_workers;
volatile sig_atomic_t g_forwarded_signal = 0;

extern "C" void forward_signal(int sig) {
  g_forwarded_signal = sig;
  for (pid_t pid : g_workers) {
    if (pid > 0) ::kill(pid, sig);
  }
}

std::vector<std::string> worker_argv(const GlobalOptions& global, const LaunchArgs& a) {
  std::vector<std::string> argv = {"interact2ar", "--log-level", to_string(log_level())};
  for (const std::string& dir : global.plugin_dirs) argv.insert(argv.end(), {"--plugin-dir", dir});
  const int64_t threads = global.threads > 0 ? global.threads : std::max<int64_t>(1, static_cast<int64_t>(std::thread::hardware_concurrency()) / a.nproc);
  argv.insert(argv.end(), {"--threads", std::to_string(threads)});
  argv.insert(argv.end(), a.command.begin(), a.command.end());
  return argv;
}

// Worker `local_rank`'s environment: this process's, with its place in the world.
std::vector<std::string> worker_environment(const LaunchArgs& a, int64_t local_rank) {
  const std::vector<std::pair<std::string, std::string>> place = {
      {"RANK", std::to_string(a.node_rank * a.nproc + local_rank)}, {"WORLD_SIZE", std::to_string(a.nproc * a.nnodes)},
      {"LOCAL_RANK", std::to_string(local_rank)}, {"LOCAL_WORLD_SIZE", std::to_string(a.nproc)},
      {"MASTER_ADDR", a.master_addr}, {"MASTER_PORT", std::to_string(a.master_port)}};
  std::vector<std::string> env;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string entry = *e;
    bool replaced = false;
    for (const auto& [name, value] : place) replaced = replaced || entry.rfind(name + "=", 0) == 0;
    if (!replaced) env.push_back(entry);
  }
  for (const auto& [name, value] : place) env.push_back(name + "=" + value);
  return env;
}

std::vector<char*> c_strings(std::vector<std::string>& strings) {
  std::vector<char*> out;
  for (std::string& s : strings) out.push_back(s.data());
  out.push_back(nullptr);
  return out;
}

// Everything is built before fork(): a child of a threaded process may only exec.
pid_t start_worker(std::vector<std::string> argv, std::vector<std::string> env) {
  const std::vector<char*> c_argv = c_strings(argv), c_env = c_strings(env);
  static const char kCannotRun[] = "interact2ar: launch: cannot run the worker (/proc/self/exe)\n";
  const pid_t pid = ::fork();
  if (pid < 0) throw IoError(std::string("launch: cannot start a worker: ") + std::strerror(errno), "fork");
  if (pid == 0) {
    ::execve("/proc/self/exe", c_argv.data(), c_env.data());
    [[maybe_unused]] const ssize_t ignored = ::write(STDERR_FILENO, kCannotRun, sizeof kCannotRun - 1);
    ::_exit(127);
  }
  return pid;
}

// The exit code a status stands for, and how to say it.
int code_of(int status) { return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status); }
std::string describe(int status) {
  return WIFEXITED(status) ? "exited with code " + std::to_string(WEXITSTATUS(status)) : "was killed by signal " + std::to_string(WTERMSIG(status));
}

}  // namespace

int launch_command(const GlobalOptions& global, const Args& args) {
  LaunchArgs a;
  if (!parse_launch_args(args, a)) return 0;
  const std::vector<std::string> argv = worker_argv(global, a);
  struct sigaction forward {}, previous[3] {};
  forward.sa_handler = forward_signal;
  sigemptyset(&forward.sa_mask);
  const int signals[3] = {SIGINT, SIGTERM, SIGHUP};
  g_workers.assign(static_cast<size_t>(a.nproc), 0);
  for (int k = 0; k < 3; ++k) sigaction(signals[k], &forward, &previous[k]);
  for (int64_t r = 0; r < a.nproc; ++r) g_workers[static_cast<size_t>(r)] = start_worker(argv, worker_environment(a, r));
  log_info("launch: ", a.nproc, " worker(s) of ", a.nproc * a.nnodes, " on node ", a.node_rank, ", rendezvous ", a.master_addr, ":", a.master_port);

  int exit_code = 0;
  int64_t running = a.nproc;
  auto stop_deadline = std::chrono::steady_clock::time_point::max();
  while (running > 0) {
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, stop_deadline == std::chrono::steady_clock::time_point::max() ? 0 : WNOHANG);
    if (pid < 0) {
      if (errno == EINTR) continue;
      break;
    }
    if (pid == 0) {  // stopping the others: wait, then insist
      if (std::chrono::steady_clock::now() > stop_deadline) {
        for (pid_t w : g_workers) if (w > 0) ::kill(w, SIGKILL);
        stop_deadline = std::chrono::steady_clock::time_point::max();
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
      continue;
    }
    int64_t rank = -1;
    for (size_t k = 0; k < g_workers.size(); ++k) {
      if (g_workers[k] == pid) {
        rank = a.node_rank * a.nproc + static_cast<int64_t>(k);
        g_workers[k] = 0;
      }
    }
    if (rank < 0) continue;
    --running;
    if (code_of(status) != 0 && exit_code == 0) {
      exit_code = code_of(status);
      if (g_forwarded_signal == 0) log_error("launch: rank ", rank, " ", describe(status), "; stopping the other workers");
      for (pid_t w : g_workers) if (w > 0) ::kill(w, SIGTERM);
      stop_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(kStopGraceSeconds);
    }
  }
  for (int k = 0; k < 3; ++k) sigaction(signals[k], &previous[k], nullptr);
  g_workers.clear();
  return exit_code;
}

}  // namespace interact2ar::cli
