// An OpenEXR output stream whose every write reaches the disk or fails: OpenEXR's own
// file stream loses the last bytes on a full disk without a word (its destructor
// flushes and ignores the error), so a truncated file could be committed
// (docs/hardening.md#full-disk).
#pragma once

#include "sampler/core/expected.h"
#include "sampler/core/output_file.h"

#include <OpenEXR/ImfIO.h>

#include <memory>
#include <string>
#include <vector>

namespace pixent {

class CheckedExrStream : public Imf::OStream {
public:
    // Creates `path`; fails with the cause, for write_error.
    static Expected<std::unique_ptr<CheckedExrStream>> create(const std::string& path);
    // Writes what is buffered and closes the file: the first error of any write, the
    // ones OpenEXR made in its destructors included.
    Status finish();
    // The first error ("" while there is none).
    const std::string& error() const { return m_file.error(); }

    void write(const char c[], int n) override;
    uint64_t tellp() override;
    void seekp(uint64_t pos) override;

private:
    explicit CheckedExrStream(const std::string& path) : Imf::OStream(path.c_str()) {}
    void flush(); // throws Iex::IoExc on failure
    CheckedFile m_file;
    std::vector<char> m_buffer;
};

} // namespace pixent
