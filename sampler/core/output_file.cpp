#include "sampler/core/output_file.h"

#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <future>
#include <system_error>
#include <unistd.h>

namespace fs = std::filesystem;

namespace pixent {

std::string temporary_path(const std::string& path) {
    static std::atomic<unsigned> counter{0};
    const fs::path p(path);
    const std::string name = "." + p.stem().string() + ".tmp-" +
                             std::to_string(::getpid()) + "-" +
                             std::to_string(counter++) + p.extension().string();
    return (p.parent_path() / name).string();
}

Status check_exr_name(const std::string& option, const std::string& path,
                      const std::string& what) {
    std::string extension = fs::path(path).extension().string();
    for (char& c : extension)
        c = char(std::tolower(static_cast<unsigned char>(c)));
    if (extension == ".exr")
        return {};
    return Error{option + " " + path + ": " + what +
                 " is OpenEXR: give a name ending in .exr"};
}

Status check_output_folder(const std::string& path) {
    const fs::path dir = fs::path(path).parent_path();
    std::error_code ec;
    if (dir.empty() || fs::is_directory(dir, ec))
        return {};
    if (fs::exists(dir, ec))
        return Error{path + ": cannot write: " + dir.string() + " is not a folder"};
    return Error{path + ": cannot write: no such folder"};
}

Error write_error(const std::string& path, const std::string& tmp, std::string what) {
    if (Status s = check_output_folder(path); !s)
        return Error{s.error()};
    for (size_t at = what.find(tmp); !tmp.empty() && at != std::string::npos;
         at = what.find(tmp, at + path.size()))
        what.replace(at, tmp.size(), path);
    return Error{path + ": cannot write: " + what};
}

namespace {

std::string cause(int error) {
    std::string text = std::strerror(error);
    if (!text.empty())
        text[0] = char(std::tolower(static_cast<unsigned char>(text[0])));
    return text;
}

} // namespace

CheckedFile::~CheckedFile() {
    if (m_fd >= 0)
        ::close(m_fd);
}

Status CheckedFile::failed() {
    if (m_error.empty())
        m_error = cause(errno);
    return Error{m_error};
}

Status CheckedFile::open(const std::string& path) {
    m_fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    return m_fd < 0 ? failed() : Status();
}

Status CheckedFile::write(const void* data, size_t bytes) {
    if (!m_error.empty() || m_fd < 0)
        return Error{m_error.empty() ? "not open" : m_error};
    const char* p = static_cast<const char*>(data);
    while (bytes > 0) {
        const ssize_t n = ::pwrite(m_fd, p, bytes, off_t(m_offset));
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0) {
            if (n == 0)
                errno = ENOSPC;
            return failed();
        }
        p += n;
        bytes -= size_t(n);
        m_offset += uint64_t(n);
    }
    return {};
}

Status CheckedFile::seek(uint64_t offset) {
    if (!m_error.empty())
        return Error{m_error};
    m_offset = offset;
    return {};
}

Status CheckedFile::close() {
    if (m_fd < 0)
        return m_error.empty() ? Status() : Status(Error{m_error});
    const int fd = m_fd;
    m_fd = -1;
    if (::close(fd) != 0)
        return failed();
    return m_error.empty() ? Status() : Status(Error{m_error});
}

Status write_whole_file(const std::string& path, std::string_view bytes) {
    CheckedFile file;
    Status s = file.open(path);
    if (s)
        s = file.write(bytes.data(), bytes.size());
    Status closed = file.close();
    return !s ? s : closed;
}

Status write_atomically(const std::string& path,
                        const std::function<Status(const std::string& tmp)>& write) {
    if (Status s = check_output_folder(path); !s)
        return s;
    const std::string tmp = temporary_path(path);
    Status status = write(tmp);
    std::error_code ec;
    if (!status) {
        fs::remove(tmp, ec);
        return write_error(path, tmp, status.error());
    }
    return commit_temporary(tmp, path);
}

Status commit_in_order(const PendingOutput& first,
                       const std::function<Expected<PendingOutput>()>& encode_second) {
    std::future<Status> first_committed;
    if (first.commit)
        first_committed = std::async(std::launch::async, first.commit);
    Expected<PendingOutput> second = encode_second();
    if (first_committed.valid()) {
        if (Status s = first_committed.get(); !s) {
            if (second && second->discard)
                second->discard();
            return s;
        }
    }
    Status status = second ? (second->commit ? second->commit() : Status())
                           : Status(Error{second.error()});
    if (!status && first.commit) {
        std::error_code ec;
        fs::remove(first.path, ec);
    }
    return status;
}

void start_writeback(const std::string& path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0)
        return;
    ::sync_file_range(fd, 0, 0, SYNC_FILE_RANGE_WRITE);
    ::close(fd);
}

Status commit_temporary(const std::string& tmp, const std::string& path) {
    auto fail = [&](const std::string& what) -> Status {
        std::error_code ec;
        fs::remove(tmp, ec);
        return write_error(path, tmp, what);
    };
    // The data reach the disk before the name does.
    const int fd = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0)
        return fail(cause(errno));
    const bool synced = ::fsync(fd) == 0;
    const int sync_errno = errno;
    ::close(fd);
    if (!synced)
        return fail(cause(sync_errno));
    std::error_code ec;
    fs::rename(tmp, path, ec);
    if (ec)
        return fail(ec.message());
    // And the rename reaches it too.
    fs::path dir = fs::path(path).parent_path();
    if (dir.empty())
        dir = ".";
    const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
        ::fsync(dfd);
        ::close(dfd);
    }
    return {};
}

bool same_file(const std::string& a, const std::string& b) {
    std::error_code ec;
    return fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec);
}

Status check_not_input(const std::string& output,
                       const std::vector<std::string>& inputs) {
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

} // namespace pixent
