#include "tests/support/run.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fcntl.h>
#include <fstream>
#include <signal.h>
#include <sstream>
#include <sys/resource.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <utility>

extern char** environ;

namespace pixent::test {

namespace {

double cpu_seconds(const struct rusage& u) {
    return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// This process's environment with `extra` set on top of it.
std::vector<std::string> environment(const std::vector<std::string>& extra) {
    std::vector<std::string> env;
    for (char** e = environ; *e; ++e) {
        const std::string entry = *e;
        const std::string name = entry.substr(0, entry.find('='));
        bool replaced = false;
        for (const std::string& x : extra)
            replaced = replaced || x.substr(0, x.find('=')) == name;
        if (!replaced)
            env.push_back(entry);
    }
    env.insert(env.end(), extra.begin(), extra.end());
    return env;
}

std::vector<char*> pointers(std::vector<std::string>& words) {
    std::vector<char*> list;
    for (std::string& w : words)
        list.push_back(w.data());
    list.push_back(nullptr);
    return list;
}

// A temporary file for a captured stream, opened for writing.
int temporary(std::string& name) {
    name = (std::filesystem::temp_directory_path() / "pixent-run-XXXXXX").string();
    return ::mkstemp(name.data());
}

// Waits for `pid`, sending `signal` once `ready` and `delay` allow.
pid_t wait_for(pid_t pid, const RunOptions& o, int& status, struct rusage& usage) {
    if (o.ready) {
        const auto poll = [&] { return ::wait4(pid, &status, WNOHANG, &usage) == pid; };
        while (!o.ready()) {
            if (poll())
                return pid;
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        const auto until =
            std::chrono::steady_clock::now() + std::chrono::duration<double>(o.delay);
        while (std::chrono::steady_clock::now() < until) {
            if (poll())
                return pid;
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        ::kill(pid, o.signal);
    }
    return ::wait4(pid, &status, 0, &usage);
}

} // namespace

RunOptions signal_when(std::function<bool()> ready, double delay, int signal) {
    RunOptions o;
    o.ready = std::move(ready);
    o.delay = delay;
    o.signal = signal;
    return o;
}

RunResult run(const std::vector<std::string>& argv, const RunOptions& o) {
    std::vector<std::string> args = argv, env = environment(o.env);
    std::vector<char*> arg_list = pointers(args), env_list = pointers(env);
    std::string out_name, err_name;
    int out_fd = -1, err_fd = -1;
    if (o.capture) {
        out_fd = temporary(out_name);
        err_fd = temporary(err_name);
    }
    RunResult r;
    const auto start = std::chrono::steady_clock::now();
    const pid_t pid = ::fork();
    if (pid == 0) {
        if (o.capture) {
            ::dup2(out_fd, STDOUT_FILENO);
            ::dup2(err_fd, STDERR_FILENO);
        }
        const int null = ::open("/dev/null", O_RDONLY);
        ::dup2(null, STDIN_FILENO);
        if (!o.dir.empty() && ::chdir(o.dir.c_str()) != 0)
            ::_exit(127);
        ::execve(arg_list[0], arg_list.data(), env_list.data());
        ::_exit(127);
    }
    if (o.capture) {
        ::close(out_fd);
        ::close(err_fd);
    }
    int status = 0;
    struct rusage usage {};
    if (pid > 0 && wait_for(pid, o, status, usage) == pid) {
        r.seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
                .count();
        if (WIFEXITED(status))
            r.status = WEXITSTATUS(status);
        if (WIFSIGNALED(status))
            r.signal = WTERMSIG(status);
        r.cpu = cpu_seconds(usage);
        r.max_rss_kib = usage.ru_maxrss;
    } else {
        std::perror(arg_list[0]);
    }
    if (o.capture) {
        r.out = read_text(out_name);
        r.err = read_text(err_name);
        ::unlink(out_name.c_str());
        ::unlink(err_name.c_str());
    }
    return r;
}

RunResult run_shell(const std::string& command, const RunOptions& options) {
    return run({"/bin/sh", "-c", command}, options);
}

RunResult run_shell(const std::filesystem::path& dir, const std::string& command) {
    RunOptions options;
    options.dir = dir;
    return run_shell(command, options);
}

std::string quote(const std::string& word) {
    std::string quoted = "'";
    for (char c : word) {
        if (c == '\'')
            quoted += "'\\''";
        else
            quoted += c;
    }
    return quoted + "'";
}

double own_cpu_seconds() {
    struct rusage u {};
    ::getrusage(RUSAGE_SELF, &u);
    return cpu_seconds(u);
}

std::string read_text(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

void write_text(const std::filesystem::path& path, const std::string& text) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << text;
}

std::vector<std::string> lines(const std::string& text) {
    std::vector<std::string> out;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);)
        out.push_back(line);
    return out;
}

} // namespace pixent::test
