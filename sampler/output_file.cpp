#include "sampler/output_file.h"

#include <atomic>
#include <filesystem>
#include <system_error>
#include <unistd.h>

namespace fs = std::filesystem;

namespace pixent {

std::string temporary_path(const std::string& path) {
    static std::atomic<unsigned> counter{0};
    const fs::path p(path);
    const std::string name = "." + p.stem().string() + ".tmp-" + std::to_string(::getpid()) +
                             "-" + std::to_string(counter++) + p.extension().string();
    return (p.parent_path() / name).string();
}

Status write_atomically(const std::string& path,
                        const std::function<Status(const std::string& tmp)>& write) {
    const std::string tmp = temporary_path(path);
    Status status = write(tmp);
    std::error_code ec;
    if (!status) {
        fs::remove(tmp, ec);
        return status;
    }
    fs::rename(tmp, path, ec);
    if (ec) {
        fs::remove(tmp, ec);
        return Error{path + ": cannot write: " + ec.message()};
    }
    return {};
}

Status check_not_input(const std::string& output, const std::vector<std::string>& inputs) {
    for (const std::string& input : inputs) {
        std::error_code ec;
        const bool same = fs::absolute(output, ec).lexically_normal() ==
                              fs::absolute(input, ec).lexically_normal() ||
                          (fs::exists(output, ec) && fs::equivalent(output, input, ec));
        if (same)
            return Error{output + ": output would overwrite the input " + input};
    }
    return {};
}

}  // namespace pixent
