#pragma once
// Runs a shell command line for the tests that drive the agv-station executable, capturing its
// standard output (redirect stderr in the command to capture it too).
#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace agv::test {

struct CommandOutcome {
  bool exited = false;  ///< ended by exit(), not by a signal
  int code = -1;        ///< exit code; -1 when not exited or not started
  std::string output;
};

inline CommandOutcome run_shell(const std::string& cmd) {
  CommandOutcome o;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return o;
  char buf[4096];
  std::size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) o.output.append(buf, n);
  const int status = pclose(p);
  o.exited = WIFEXITED(status);
  o.code = o.exited ? WEXITSTATUS(status) : -1;
  return o;
}

}  // namespace agv::test
