#include "sampler/exr_output.h"

#include "sampler/output_file.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfFloatAttribute.h>
#include <OpenEXR/ImfThreading.h>
#include <OpenEXR/ImfVecAttribute.h>

#include <algorithm>
#include <vector>

// OpenEXR 3 names its public namespace Imf; no alias (clang refuses it as a redefinition).

namespace pixent {

namespace {

Imf::Compression compression_of(const std::string& name) {
    if (name == "rle")
        return Imf::RLE_COMPRESSION;
    if (name == "zips")
        return Imf::ZIPS_COMPRESSION;
    if (name == "zip")
        return Imf::ZIP_COMPRESSION;
    if (name == "piz")
        return Imf::PIZ_COMPRESSION;
    return Imf::NO_COMPRESSION;
}

void insert_attributes(const OIIO::ImageSpec& spec, Imf::Header& header) {
    for (const OIIO::ParamValue& p : spec.extra_attribs) {
        const std::string name = p.name().string();
        const OIIO::TypeDesc t = p.type();
        if (name == "compression" || name == "DateTime")
            continue;
        if (t == OIIO::TypeFloat)
            header.insert(name, Imf::FloatAttribute(p.get_float()));
        else if (t == OIIO::TypeInt)
            header.insert(name, Imf::IntAttribute(p.get_int()));
        else if (t == OIIO::TypeString)
            header.insert(name, Imf::StringAttribute(p.get_string()));
        else if (t.basetype == OIIO::TypeDesc::FLOAT && t.basevalues() == 3) {
            const float* v = static_cast<const float*>(p.data());
            header.insert(name, Imf::V3fAttribute(Imath::V3f(v[0], v[1], v[2])));
        }
    }
}

}  // namespace

Status write_float_exr(const std::string& path, const OIIO::ImageSpec& spec,
                       const std::function<Status(int, int, std::span<float>)>& rows) {
    const Imath::Box2i data({spec.x, spec.y},
                            {spec.x + spec.width - 1, spec.y + spec.height - 1});
    const Imath::Box2i display({spec.full_x, spec.full_y},
                               {spec.full_x + spec.full_width - 1,
                                spec.full_y + spec.full_height - 1});
    Imf::Header header(display, data);
    header.compression() = compression_of(spec.get_string_attribute("compression"));
    for (const std::string& name : spec.channelnames)
        header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    insert_attributes(spec, header);

    const int nc = spec.nchannels;
    return write_atomically(path, [&](const std::string& tmp) -> Status {
        try {
            Imf::OutputFile file(tmp.c_str(), header, Imf::globalThreadCount());
            const int block = 64;
            std::vector<float> buffer;
            for (int y = spec.y; y < spec.y + spec.height; y += block) {
                const int y1 = std::min(y + block, spec.y + spec.height);
                buffer.resize(size_t(y1 - y) * spec.width * nc);
                if (Status s = rows(y, y1, buffer); !s)
                    return s;
                // The slices address pixel (x, y) at base + x * xstride + y * ystride.
                const size_t xs = sizeof(float) * nc, ys = xs * spec.width;
                char* base = reinterpret_cast<char*>(buffer.data()) -
                             ptrdiff_t(spec.x) * ptrdiff_t(xs) - ptrdiff_t(y) * ptrdiff_t(ys);
                Imf::FrameBuffer fb;
                for (int c = 0; c < nc; ++c)
                    fb.insert(spec.channelnames[c],
                              Imf::Slice(Imf::FLOAT, base + c * sizeof(float), xs, ys));
                file.setFrameBuffer(fb);
                file.writePixels(y1 - y);
            }
        } catch (const std::exception& e) {
            return Error{path + ": cannot write: " + e.what()};
        }
        return {};
    });
}

}  // namespace pixent
