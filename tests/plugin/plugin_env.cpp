#include "tests/plugin/plugin_env.h"

#include <cmath>
#include <sstream>

namespace pixent::test {

std::string plugin_dir() {
    return PIXENT_TEST_PLUGIN_DIR;
}
std::string plugin_file() {
    return PIXENT_TEST_PLUGIN_FILE;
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
        "R",          "G",          "B",          "spp",       "H.R",     "H.G",
        "H.B",        "Q.R",        "Q.G",        "Q.B",       "Q",       "C.R",
        "C.G",        "C.B",        "C",          "CB.R",      "CB.G",    "CB.B",
        "CB",         "Hg",         "Qg",         "Cg",        "CgB",     "CgL",
        "mitchell.R", "mitchell.G", "mitchell.B", "mitchell",  "p",       "pd",
        "blend",      "var",        "sigma",      "sigma3",    "halfbuf", "relerr",
        "relsigma",   "relsigma3",  "dispsigma",  "dispsigma3"};
    return channels;
}

double h2(double x) {
    if (x <= 0 || x >= 1)
        return 0;
    return -x * std::log2(x) - (1 - x) * std::log2(1 - x);
}

} // namespace pixent::test
