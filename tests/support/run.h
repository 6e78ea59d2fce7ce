// Running a program from a test or a benchmark: its arguments, working folder and extra
// environment; its exit status or signal, its stdout and stderr, its wall time, CPU time
// and peak memory. Optionally signalled partway through.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace pixent::test {

struct RunOptions {
    std::filesystem::path dir; // working folder; empty: this process's
    std::vector<std::string>
        env;             // "NAME=value", set on top of this process's environment
    bool capture = true; // stdout and stderr into RunResult; else inherited
    // When set, polled every 10 ms: once it returns true, `delay` seconds later, `signal`
    // is sent to the program if it still runs.
    std::function<bool()> ready;
    double delay = 0;
    int signal = 0;
};

// Options that send `signal` `delay` seconds after `ready` first returns true.
RunOptions signal_when(std::function<bool()> ready, double delay, int signal);

struct RunResult {
    int status = -1; // exit status; -1 if it was killed by a signal or did not start
    int signal = 0;  // the signal that ended it, or 0
    std::string out, err;
    double seconds = 0; // wall time
    double cpu = 0;     // user plus system time, every thread
    long max_rss_kib = 0;
};

// Runs argv[0] (a path, not searched for) with argv, stdin from /dev/null.
RunResult run(const std::vector<std::string>& argv, const RunOptions& options = {});
// Runs a command line through /bin/sh -c.
RunResult run_shell(const std::string& command, const RunOptions& options = {});
// Runs a command line through /bin/sh -c in `dir`.
RunResult run_shell(const std::filesystem::path& dir, const std::string& command);

// Single-quotes a word for the shell.
std::string quote(const std::string& word);

// CPU time (user and system, all threads) this process has used so far.
double own_cpu_seconds();

// The whole of a file, as bytes; empty if it cannot be read.
std::string read_text(const std::filesystem::path& path);
void write_text(const std::filesystem::path& path, const std::string& text);
// The lines of a text.
std::vector<std::string> lines(const std::string& text);

} // namespace pixent::test
