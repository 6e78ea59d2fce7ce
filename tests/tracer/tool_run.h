// Running the real programs from tests.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>

namespace pixent::test {

struct RunResult {
    int status = -1;
    std::string out, err;
};

inline std::string quote(const std::string& s) {
    std::string q = "'";
    for (char c : s)
        q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

inline std::string slurp(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

// Runs `command` (already quoted) in `dir`, capturing stdout and stderr.
inline RunResult run(const std::filesystem::path& dir, const std::string& command) {
    const auto out = dir / "stdout.txt", err = dir / "stderr.txt";
    const std::string full = "cd " + quote(dir.string()) + " && " + command + " > " +
                             quote(out.string()) + " 2> " + quote(err.string());
    RunResult r;
    const int rc = std::system(full.c_str());
    r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    std::filesystem::remove(out);
    std::filesystem::remove(err);
    return r;
}

inline std::string trace_exe() {
    return quote(PIXENT_TRACE_EXE);
}

} // namespace pixent::test
