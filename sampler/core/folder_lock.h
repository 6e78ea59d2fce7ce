// pixent: one run per output folder (docs/hardening.md#one-run-per-folder). A lock file
// DIR/.pixent.lock holds "HOST PID" of its holder and is flock()ed for the run; the
// kernel drops the flock when the holder ends, however it ends, so a file left by a
// crash is stale and is taken over.
#pragma once

#include "sampler/core/expected.h"

#include <memory>
#include <string>

namespace pixent {

inline constexpr const char* kFolderLockName = ".pixent.lock";

class FolderLock {
public:
    // Takes the lock on the existing folder `dir`, or fails naming the holder:
    // "DIR: in use by another run (pid PID on HOST); wait for it or give another
    // folder".
    static Expected<std::unique_ptr<FolderLock>> acquire(const std::string& dir);
    // Removes the lock file and drops the lock.
    ~FolderLock();
    FolderLock(const FolderLock&) = delete;
    FolderLock& operator=(const FolderLock&) = delete;

private:
    FolderLock() = default;
    std::string m_path;
    int m_fd = -1;
};

// This machine's name, as lock files record it.
std::string host_name();

} // namespace pixent
