#include "sampler/format/exr_output.h"

#include "sampler/core/output_file.h"
#include "sampler/format/exr_stream.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFloatAttribute.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfThreading.h>
#include <OpenEXR/ImfVecAttribute.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <optional>
#include <vector>

#include <fcntl.h>
#include <unistd.h>

// OpenEXR 3 names its public namespace Imf; no alias (clang refuses it as a
// redefinition).

namespace pixent {

namespace {

// Rows of `nc` floats a pixel, as OpenEXR slices: pixel (x, y) lives at
// base + x * xstride + y * ystride, so the base is offset by the rows' origin.
void write_pixels(Imf::OutputFile& file, const FloatExrSpec& spec, int y0, int y1,
                  const float* rows) {
    const size_t nc = spec.channels.size();
    const size_t xs = sizeof(float) * nc, ys = xs * size_t(spec.width());
    char* base = reinterpret_cast<char*>(const_cast<float*>(rows)) -
                 ptrdiff_t(spec.data_window().min.x) * ptrdiff_t(xs) -
                 ptrdiff_t(y0) * ptrdiff_t(ys);
    Imf::FrameBuffer fb;
    for (size_t c = 0; c < nc; ++c)
        fb.insert(spec.channels[c],
                  Imf::Slice(Imf::FLOAT, base + c * sizeof(float), xs, ys));
    file.setFrameBuffer(fb);
    file.writePixels(y1 - y0);
}

// The value bytes of a fixed-size attribute (float, int, V3f) as OpenEXR stores them:
// little-endian, as on every machine pixent builds for.
bool attribute_bytes(const Imf::Attribute& a, std::string& bytes) {
    if (auto* f = dynamic_cast<const Imf::FloatAttribute*>(&a))
        bytes.assign(reinterpret_cast<const char*>(&f->value()), 4);
    else if (auto* i = dynamic_cast<const Imf::IntAttribute*>(&a))
        bytes.assign(reinterpret_cast<const char*>(&i->value()), 4);
    else if (auto* v = dynamic_cast<const Imf::V3fAttribute*>(&a))
        bytes.assign(reinterpret_cast<const char*>(&v->value().x), 12);
    else
        return false;
    return true;
}

// Overwrites the values of the fixed-size attributes of `header` in the single-part
// header of the OpenEXR file `file` (which OpenEXR has just written, the temporary
// name of `path`, which the messages name): the header is walked attribute by
// attribute from the start of the file.
Status patch_header(const std::string& file, const std::string& path,
                    const Imf::Header& header) {
    const int fd = ::open(file.c_str(), O_RDWR);
    if (fd < 0)
        return Error{path +
                     ": cannot reopen to finish its header: " + std::strerror(errno)};
    struct Closer {
        int fd;
        ~Closer() { ::close(fd); }
    } closer{fd};
    // A maps header is a few kilobytes; 1 MiB bounds the walk.
    std::string head(size_t(1) << 20, '\0');
    const ssize_t got = ::pread(fd, head.data(), head.size(), 0);
    if (got < 8)
        return Error{path + ": cannot read back its header"};
    head.resize(size_t(got));
    std::vector<std::pair<std::string, size_t>> values; // name, offset of its value
    size_t at = 8;
    auto read_name = [&](std::string& name) {
        const size_t end = head.find('\0', at);
        if (end == std::string::npos)
            return false;
        name = head.substr(at, end - at);
        at = end + 1;
        return true;
    };
    for (;;) {
        std::string name, type;
        if (!read_name(name))
            return Error{path + ": its header does not end"};
        if (name.empty())
            break;
        int32_t size = 0;
        if (!read_name(type) || at + 4 > head.size())
            return Error{path + ": its header does not end"};
        std::memcpy(&size, head.data() + at, 4);
        at += 4;
        if (size < 0 || at + size_t(size) > head.size())
            return Error{path + ": its header does not end"};
        values.emplace_back(name + '\0' + type + '\0' + std::to_string(size), at);
        at += size_t(size);
    }
    for (auto a = header.begin(); a != header.end(); ++a) {
        std::string bytes;
        if (!attribute_bytes(a.attribute(), bytes))
            continue;
        const std::string type = a.attribute().typeName();
        const std::string key =
            std::string(a.name()) + '\0' + type + '\0' + std::to_string(bytes.size());
        auto it = std::find_if(values.begin(), values.end(),
                               [&](const auto& v) { return v.first == key; });
        if (it == values.end())
            return Error{path + ": its header has no " + type + " attribute " + a.name()};
        if (::pwrite(fd, bytes.data(), bytes.size(), off_t(it->second)) !=
            ssize_t(bytes.size()))
            return Error{path + ": cannot write its header: " + std::strerror(errno)};
    }
    return {};
}

} // namespace

FloatExrSpec::FloatExrSpec(const Imath::Box2i& data_window,
                           const Imath::Box2i& display_window,
                           std::vector<std::string> channel_names,
                           Imf::Compression compression)
    : header(display_window, data_window), channels(std::move(channel_names)) {
    header.compression() = compression;
    for (const std::string& name : channels)
        header.channels().insert(name, Imf::Channel(Imf::FLOAT));
}

struct FloatExrStream::Impl {
    explicit Impl(const FloatExrSpec& s) : spec(s) {}
    std::string path, tmp;
    FloatExrSpec spec;
    std::unique_ptr<CheckedExrStream> stream; // outlives `file`, which writes to it
    std::unique_ptr<Imf::OutputFile> file;
    // Why a write failed: the stream's cause when it has one (a full disk), else
    // OpenEXR's message.
    Error failure(const std::exception& e) const {
        return write_error(
            path, tmp, stream && !stream->error().empty() ? stream->error() : e.what());
    }
    int next_row = 0;
    std::optional<WritebackPacer> writeback;
    bool closed = false;
    bool done = false; // committed: the temporary file is the output now
};

FloatExrStream::FloatExrStream(const FloatExrSpec& spec)
    : m_impl(std::make_unique<Impl>(spec)) {}

FloatExrStream::~FloatExrStream() {
    if (m_impl->done)
        return;
    try {
        m_impl->file.reset();
    } catch (const std::exception&) {
    }
    m_impl->stream.reset();
    std::error_code ec;
    std::filesystem::remove(m_impl->tmp, ec);
}

Expected<std::unique_ptr<FloatExrStream>>
FloatExrStream::create(const std::string& path, const FloatExrSpec& spec) {
    std::unique_ptr<FloatExrStream> s(new FloatExrStream(spec));
    Impl& impl = *s->m_impl;
    impl.path = path;
    impl.tmp = temporary_path(path);
    impl.writeback.emplace(impl.tmp);
    impl.next_row = spec.data_window().min.y;
    auto stream = CheckedExrStream::create(impl.tmp);
    if (!stream)
        return write_error(path, impl.tmp, stream.error());
    impl.stream = std::move(*stream);
    try {
        impl.file = std::make_unique<Imf::OutputFile>(*impl.stream, spec.header,
                                                      Imf::globalThreadCount());
    } catch (const std::exception& e) {
        Error failed = impl.failure(e);
        impl.stream.reset();
        std::error_code ec;
        std::filesystem::remove(impl.tmp, ec);
        return failed;
    }
    return s;
}

Status FloatExrStream::write_rows(int y0, int y1, std::span<const float> rows) {
    Impl& impl = *m_impl;
    if (!impl.file || y0 != impl.next_row || y1 > impl.spec.data_window().max.y + 1 ||
        rows.size() !=
            size_t(y1 - y0) * size_t(impl.spec.width()) * impl.spec.channels.size())
        return Error{impl.path + ": rows out of order"};
    try {
        write_pixels(*impl.file, impl.spec, y0, y1, rows.data());
    } catch (const std::exception& e) {
        return impl.failure(e);
    }
    impl.next_row = y1;
    impl.writeback->wrote(rows.size_bytes());
    return {};
}

Status FloatExrStream::close(const FloatExrSpec& final_spec) {
    Impl& impl = *m_impl;
    if (!impl.file || impl.next_row != impl.spec.data_window().max.y + 1)
        return Error{impl.path + ": incomplete"};
    try {
        impl.file.reset(); // writes the offset table, ignoring a failure
    } catch (const std::exception& e) {
        return impl.failure(e);
    }
    if (Status s = impl.stream->finish(); !s)
        return write_error(impl.path, impl.tmp, s.error());
    if (Status s = patch_header(impl.tmp, impl.path, final_spec.header); !s)
        return s;
    impl.closed = true;
    return {};
}

Status FloatExrStream::commit() {
    Impl& impl = *m_impl;
    if (!impl.closed || impl.done)
        return Error{impl.path + ": " + (impl.done ? "committed twice" : "not closed")};
    impl.done = true; // commit_temporary removes the temporary file if it fails
    return commit_temporary(impl.tmp, impl.path);
}

Status FloatExrStream::finish(const FloatExrSpec& final_spec) {
    if (Status s = close(final_spec); !s)
        return s;
    return commit();
}

Status write_float_exr(const std::string& path, const FloatExrSpec& spec,
                       const std::function<Status(int, int, std::span<float>)>& rows) {
    auto stream = write_float_exr_uncommitted(path, spec, rows);
    if (!stream)
        return Error{stream.error()};
    return (*stream)->commit();
}

Expected<std::unique_ptr<FloatExrStream>> write_float_exr_uncommitted(
    const std::string& path, const FloatExrSpec& spec,
    const std::function<Status(int, int, std::span<float>)>& rows) {
    auto stream = FloatExrStream::create(path, spec);
    if (!stream)
        return Error{stream.error()};
    const int block = 64;
    const int y_end = spec.data_window().max.y + 1;
    std::vector<float> buffer;
    for (int y = spec.data_window().min.y; y < y_end; y += block) {
        const int y1 = std::min(y + block, y_end);
        buffer.resize(size_t(y1 - y) * size_t(spec.width()) * spec.channels.size());
        if (Status s = rows(y, y1, buffer); !s)
            return Error{s.error()};
        if (Status s = (*stream)->write_rows(y, y1, buffer); !s)
            return Error{s.error()};
    }
    if (Status s = (*stream)->close(spec); !s)
        return Error{s.error()};
    return stream;
}

} // namespace pixent
