// What the benchmarks need to time a program as a user runs it: wall time, CPU time and
// peak memory of a child process, and the CPU time of this one.
#pragma once

#include <string>
#include <sys/resource.h>
#include <vector>

namespace pixent::bench {

// User plus system time in a rusage, every thread.
double cpu_seconds(const struct rusage& usage);
// CPU time (user and system, all threads) this process has used so far.
double own_cpu_seconds();

struct ChildRun {
    int status = -1; // exit status, -1 if it did not exit normally or did not start
    double seconds = 0, cpu = 0;
    long max_rss_kib = 0;
};

// Runs args[0] (a path, not searched for) with args, and waits for it with wait4, which
// gives its peak resident set. `extra_env` entries ("NAME=value") are added to this
// process's environment.
ChildRun run_child(const std::vector<std::string>& args,
                   const std::vector<std::string>& extra_env = {});

} // namespace pixent::bench
