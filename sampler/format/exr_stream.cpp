#include "sampler/format/exr_stream.h"

#include <OpenEXR/IexBaseExc.h>

#include <cstring>

namespace pixent {

namespace {
// Writes gathered into 1 MiB: OpenEXR hands its chunks over in small pieces.
constexpr size_t kBufferBytes = size_t(1) << 20;
} // namespace

Expected<std::unique_ptr<CheckedExrStream>>
CheckedExrStream::create(const std::string& path) {
    std::unique_ptr<CheckedExrStream> s(new CheckedExrStream(path));
    if (Status opened = s->m_file.open(path); !opened)
        return Error{opened.error()};
    s->m_buffer.reserve(kBufferBytes);
    return s;
}

void CheckedExrStream::flush() {
    Status s = m_file.write(m_buffer.data(), m_buffer.size());
    m_buffer.clear();
    if (!s)
        throw Iex::IoExc(s.error());
}

void CheckedExrStream::write(const char c[], int n) {
    if (n < 0)
        throw Iex::IoExc("negative write");
    if (m_buffer.size() + size_t(n) > kBufferBytes)
        flush();
    if (size_t(n) >= kBufferBytes) {
        if (Status s = m_file.write(c, size_t(n)); !s)
            throw Iex::IoExc(s.error());
        return;
    }
    m_buffer.insert(m_buffer.end(), c, c + n);
}

uint64_t CheckedExrStream::tellp() {
    return m_file.tell() + m_buffer.size();
}

void CheckedExrStream::seekp(uint64_t pos) {
    flush();
    if (Status s = m_file.seek(pos); !s)
        throw Iex::IoExc(s.error());
}

Status CheckedExrStream::finish() {
    Status written = m_file.write(m_buffer.data(), m_buffer.size());
    m_buffer.clear();
    Status closed = m_file.close();
    return !written ? written : closed;
}

} // namespace pixent
