#include "tests/plugin/plugin_env.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <sys/wait.h>

namespace pixent::test {

std::string plugin_dir() {
    return PIXENT_TEST_PLUGIN_DIR;
}
std::string plugin_file() {
    return PIXENT_TEST_PLUGIN_FILE;
}

std::string scratch_dir(const std::string& test_name) {
    const std::filesystem::path dir =
        std::filesystem::path(PIXENT_TEST_SCRATCH) / test_name;
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    return dir.string();
}

namespace {
std::string slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
}
} // namespace

CommandResult run(const std::string& command) {
    static int serial = 0;
    const std::filesystem::path dir = std::filesystem::path(PIXENT_TEST_SCRATCH) / "run";
    std::filesystem::create_directories(dir);
    const std::string stem =
        (dir / std::to_string(::getpid())).string() + "." + std::to_string(serial++);
    const std::string out = stem + ".out", err = stem + ".err";
    const int raw =
        std::system(("(" + command + ") >" + quote(out) + " 2>" + quote(err)).c_str());
    CommandResult result;
    result.status = (raw != -1 && WIFEXITED(raw)) ? WEXITSTATUS(raw) : -1;
    result.out = slurp(out);
    result.err = slurp(err);
    std::filesystem::remove(out);
    std::filesystem::remove(err);
    return result;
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

std::vector<std::string> lines_starting_with(const std::string& text,
                                             const std::string& prefix) {
    std::vector<std::string> lines;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);)
        if (line.rfind(prefix, 0) == 0)
            lines.push_back(line);
    return lines;
}

const std::vector<std::string>& contract_channels() {
    static const std::vector<std::string> channels = {
        "R",   "G",    "B",     "spp",        "H.R",        "H.G",        "H.B",
        "Q.R", "Q.G",  "Q.B",   "Q",          "C.R",        "C.G",        "C.B",
        "C",   "CB.R", "CB.G",  "CB.B",       "CB",         "Hg",         "Qg",
        "Cg",  "CgB",  "CgL",   "mitchell.R", "mitchell.G", "mitchell.B", "mitchell",
        "p",   "pd",   "blend", "var"};
    return channels;
}

double h2(double x) {
    if (x <= 0 || x >= 1)
        return 0;
    return -x * std::log2(x) - (1 - x) * std::log2(1 - x);
}

} // namespace pixent::test
