// pixent: outputs that appear whole or not at all (docs/file-formats.md section 1).
#pragma once

#include "sampler/core/expected.h"

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace pixent {

// A temporary name in the same folder as `path`, keeping its extension so that
// OIIO picks the right format: "dir/.name.tmp-PID-N.ext".
std::string temporary_path(const std::string& path);

// Fails unless `path` ends in ".exr", in any case: `what`, say "a deep file", is
// OpenEXR, and other programs pick a file's format by its name. The message is
// "OPTION PATH: WHAT is OpenEXR: give a name ending in .exr".
Status check_exr_name(const std::string& option, const std::string& path,
                      const std::string& what);

// Fails, naming `path`, when the folder `path` would be written in is missing or is not
// a folder: "PATH: cannot write: no such folder". The programs check their outputs
// with it before any work; the writers create no folder (docs/file-formats.md
// section 1).
Status check_output_folder(const std::string& path);

// Why writing `path` through its temporary name `tmp` failed, naming the user's path
// and never the temporary one: the missing folder when that is why, else
// "PATH: cannot write: WHAT" with `tmp` replaced by `path` in `what`.
Error write_error(const std::string& path, const std::string& tmp, std::string what);

// A new file written through its descriptor, every write and the close checked: a
// full disk is an error here, never a silently short file (docs/hardening.md#full-disk).
// Each error is the cause as strerror gives it, in lower case ("no space left on
// device"), for write_error; after one, every call fails with it.
class CheckedFile {
public:
    CheckedFile() = default;
    ~CheckedFile();
    CheckedFile(const CheckedFile&) = delete;
    CheckedFile& operator=(const CheckedFile&) = delete;
    Status open(const std::string& path);
    Status write(const void* data, size_t bytes);
    Status seek(uint64_t offset);
    uint64_t tell() const { return m_offset; }
    Status close();
    const std::string& error() const { return m_error; } // the first, or ""

private:
    Status failed();
    int m_fd = -1;
    uint64_t m_offset = 0;
    std::string m_error;
};

// Writes `bytes` to the new file `path` with CheckedFile.
Status write_whole_file(const std::string& path, std::string_view bytes);

// Makes a complete temporary file the output: fsync of `tmp`, rename to `path`, fsync
// of the folder, so that after a crash or a power cut `path` is either absent, the old
// file, or the whole new one. On failure `tmp` is removed.
Status commit_temporary(const std::string& tmp, const std::string& path);

// Starts writing the pages of `path` written so far to the disk, without waiting for
// them, so that the fsync of commit_temporary has little left to wait for. Best effort.
void start_writeback(const std::string& path);

// Calls start_writeback on a file being written every kBytes of what is handed to its
// writer (the maps file, the deep file), so that the disk takes it while the rest is
// made.
class WritebackPacer {
public:
    static constexpr size_t kBytes = size_t(32) << 20;
    explicit WritebackPacer(std::string path) : m_path(std::move(path)) {}
    void wrote(size_t bytes) {
        m_unflushed += bytes;
        if (m_unflushed >= kBytes) {
            start_writeback(m_path);
            m_unflushed = 0;
        }
    }

private:
    std::string m_path;
    size_t m_unflushed = 0;
};

// Writes `path` by calling `write(tmp)` on a temporary name, then commit_temporary once
// `write` succeeded. On failure the temporary file is removed and the error is
// write_error's, `write` returning only why it failed.
Status write_atomically(const std::string& path,
                        const std::function<Status(const std::string& tmp)>& write);

// An output left whole at its temporary name: `commit` makes it the output, `discard`
// removes it. Either may be called once.
struct PendingOutput {
    std::string path;
    std::function<Status()> commit;
    std::function<void()> discard;
};

// Commits `first` on a thread of its own while `encode_second` writes the second output
// to its temporary name, then commits the second: the first's commit (fsync, rename,
// fsync of the folder) waits on the disk while the second is encoded, and the two
// fsyncs never contend. Both outputs appear or neither: when one fails, the other is
// discarded, or removed if it was committed. `encode_second` may return an empty
// PendingOutput (no second file).
Status commit_in_order(const PendingOutput& first,
                       const std::function<Expected<PendingOutput>()>& encode_second);

// True when `a` and `b` name the same existing file (a symlink to it or a hard link).
bool same_file(const std::string& a, const std::string& b);

// Fails when `output` is one of `inputs`: the same path, a symlink to it or a hard link.
Status check_not_input(const std::string& output, const std::vector<std::string>& inputs);

} // namespace pixent
