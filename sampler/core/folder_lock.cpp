#include "sampler/core/folder_lock.h"

#include <cerrno>
#include <climits>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

namespace pixent {

std::string host_name() {
    char name[HOST_NAME_MAX + 1] = {};
    if (::gethostname(name, sizeof name - 1) != 0)
        return "unknown";
    return name;
}

namespace {

// The holder's "HOST PID" as the file says it; "" when empty or unreadable.
std::string holder_of(int fd) {
    char text[512] = {};
    const ssize_t n = ::pread(fd, text, sizeof text - 1, 0);
    if (n <= 0)
        return "";
    std::string s(text, size_t(n));
    while (!s.empty() && (s.back() == '\n' || s.back() == ' '))
        s.pop_back();
    return s;
}

std::string describe(const std::string& holder) {
    const size_t space = holder.rfind(' ');
    if (holder.empty() || space == std::string::npos)
        return "another run";
    return "another run (pid " + holder.substr(space + 1) + " on " +
           holder.substr(0, space) + ")";
}

} // namespace

Expected<std::unique_ptr<FolderLock>> FolderLock::acquire(const std::string& dir) {
    const std::string path = (std::filesystem::path(dir) / kFolderLockName).string();
    // A holder that removes the file between our open and flock leaves us a lock on
    // a removed file: try again on the new one.
    for (int attempt = 0; attempt < 100; ++attempt) {
        const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
        if (fd < 0)
            return Error{dir + ": cannot lock: " + std::strerror(errno)};
        if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
            const int error = errno;
            const std::string holder = holder_of(fd);
            ::close(fd);
            if (error == EWOULDBLOCK)
                return Error{dir + ": in use by " + describe(holder) +
                             "; wait for it or give another folder"};
            return Error{dir + ": cannot lock: " + std::strerror(error)};
        }
        struct stat held {
        }, named{};
        if (::fstat(fd, &held) != 0 || ::stat(path.c_str(), &named) != 0 ||
            held.st_ino != named.st_ino || held.st_dev != named.st_dev) {
            ::close(fd);
            continue;
        }
        // Ours: a stale holder's line (a crashed run's) is replaced.
        const std::string line = host_name() + " " + std::to_string(::getpid()) + "\n";
        if (::ftruncate(fd, 0) != 0 ||
            ::pwrite(fd, line.data(), line.size(), 0) != ssize_t(line.size())) {
            const int error = errno;
            ::close(fd);
            return Error{dir + ": cannot lock: " + std::strerror(error)};
        }
        std::unique_ptr<FolderLock> lock(new FolderLock);
        lock->m_path = path;
        lock->m_fd = fd;
        return lock;
    }
    return Error{dir + ": cannot lock: its lock file keeps changing"};
}

FolderLock::~FolderLock() {
    if (m_fd < 0)
        return;
    // Removed while still held, so that no one takes the lock on a file about to go.
    ::unlink(m_path.c_str());
    ::close(m_fd);
}

} // namespace pixent
