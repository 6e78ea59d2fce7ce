#include "tests/bench/child_run.h"

#include <chrono>
#include <cstdio>
#include <spawn.h>
#include <sys/wait.h>

extern char** environ;

namespace pixent::bench {

double cpu_seconds(const struct rusage& u) {
    return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double own_cpu_seconds() {
    struct rusage u {};
    getrusage(RUSAGE_SELF, &u);
    return cpu_seconds(u);
}

ChildRun run_child(const std::vector<std::string>& args,
                   const std::vector<std::string>& extra_env) {
    std::vector<char*> argv;
    for (const std::string& a : args)
        argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    std::vector<char*> envp;
    for (char** e = environ; *e; ++e)
        envp.push_back(*e);
    for (const std::string& e : extra_env)
        envp.push_back(const_cast<char*>(e.c_str()));
    envp.push_back(nullptr);
    ChildRun run;
    const auto start = std::chrono::steady_clock::now();
    pid_t pid = 0;
    if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), envp.data()) != 0) {
        std::perror(argv[0]);
        return run;
    }
    int status = 0;
    struct rusage usage {};
    if (wait4(pid, &status, 0, &usage) < 0)
        return run;
    run.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    run.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    run.max_rss_kib = usage.ru_maxrss;
    run.cpu = cpu_seconds(usage);
    return run;
}

} // namespace pixent::bench
